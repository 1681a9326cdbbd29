//! Issue 2's acceptance: the canonical scene in flat mode on lavapipe, checked pixel by pixel
//! against the lecture's equation evaluated on the CPU with the same face normal.

mod common;

use ashade::reference::ray_cast;
use ashade::scene::Light;
use ashade::Scene;
use common::{assert_clean, renderer, unorm, SignedMean};
use glam::DVec3;

/// c = c_r (c_a + c_l max(0, n·l)) for the canonical material and light.
fn lambert(scene: &Scene, n: DVec3) -> [f64; 3] {
    let m = &scene.objects[0].material;
    let l = scene.lights[0].toward(DVec3::ZERO);
    let cl = scene.lights[0].color();
    std::array::from_fn(|k| m.color[k] as f64 * (scene.ambient[k] as f64 + cl[k] as f64 * n.dot(l).max(0.0)))
}

#[test]
fn canonical_sphere_flat_matches_the_cpu_formula() {
    let scene =
        Scene::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/lecture-sphere.toml"))
            .expect("canonical scene loads");
    assert_eq!(scene.size, (512, 512));
    assert_eq!(scene.triangle_count(), 4 * 64 * 63);
    let mut r = renderer();
    let frame = r.render(&scene).expect("render");
    assert_eq!((frame.width, frame.height, frame.rgba.len()), (512, 512, 512 * 512 * 4));

    let mesh = &scene.objects[0].mesh;
    let cam = &scene.camera;
    let hit = |x: f64, y: f64| {
        ray_cast(mesh, &glam::DMat4::IDENTITY, cam.eye, cam.ray_direction(x, y, 512, 512)).map(|h| h.triangle)
    };
    let (mut checked, mut background, mut worst) = (0, 0, 0);
    let mut means = [SignedMean::default(); 3];
    for py in (4..512).step_by(12) {
        for px in (4..512).step_by(12) {
            let (x, y) = (px as f64 + 0.5, py as f64 + 0.5);
            let here = hit(x, y);
            // Only pixels whose neighbours one pixel away see the same triangle (or the same
            // nothing): on an edge the rasteriser may pick either side.
            let stable = [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)]
                .iter()
                .all(|(dx, dy)| hit(x + dx, y + dy) == here);
            if !stable {
                continue;
            }
            let got = frame.pixel(px, py);
            match here {
                None => {
                    assert_eq!(got, [0, 0, 0, 255], "background at ({px},{py})");
                    background += 1;
                }
                Some(t) => {
                    let n = mesh.face_normal(t).expect("sphere has no degenerate triangles");
                    let want = lambert(&scene, n);
                    for k in 0..3 {
                        means[k].add(got[k], want[k]);
                        let d = (got[k] as i32 - unorm(want[k])).abs();
                        worst = worst.max(d);
                        // Float → UNORM may round either way (Vulkan spec): ±1.
                        assert!(
                            d <= 1,
                            "pixel ({px},{py}) channel {k}: got {} want {:.3}",
                            got[k],
                            255.0 * want[k]
                        );
                    }
                    assert_eq!(got[3], 255);
                    checked += 1;
                }
            }
        }
    }
    // A defect of a fraction of a step on every face passes ±1 but moves the mean.
    let mean = means.map(|m| m.check("flat, canonical sphere"));
    println!(
        "flat: {checked} surface pixels within ±1/255 (worst {worst}, mean {mean:+.3?}), {background} background pixels"
    );
    // The sphere covers about 57% of the frame and the grid has 43×43 points; with facets
    // about 10 px across, some 450 of its ~1050 surface points sit clear of every edge.
    assert!(checked > 300, "only {checked} surface pixels checked");
    assert!(background > 400, "only {background} background pixels checked");
    assert_eq!(r.pipelines_created(), 1);
    assert_clean(r);
}

#[test]
fn image_row_zero_is_the_top_and_x_grows_right() {
    let mut scene = Scene::lecture_sphere(32).unwrap();
    scene.size = (128, 96);
    let mut r = renderer();
    let brightness = |f: &ashade::Frame, x: u32, y: u32| f.pixel(x, y)[..3].iter().map(|&c| c as u32).sum::<u32>();

    scene.set_light(Light::Directional {
        direction: DVec3::Y,
        color: [0.8; 3],
    });
    let lit_from_above = r.render(&scene).unwrap();
    assert_eq!((lit_from_above.width, lit_from_above.height), (128, 96));
    let (top, bottom) = (brightness(&lit_from_above, 64, 20), brightness(&lit_from_above, 64, 76));
    assert!(
        top > bottom + 100,
        "light from +Y must light the top rows: top {top}, bottom {bottom}"
    );

    scene.set_light(Light::Directional {
        direction: DVec3::X,
        color: [0.8; 3],
    });
    let lit_from_right = r.render(&scene).unwrap();
    let (left, right) = (brightness(&lit_from_right, 30, 48), brightness(&lit_from_right, 98, 48));
    assert!(
        right > left + 100,
        "light from +X must light the right side: left {left}, right {right}"
    );
    // One pipeline, reused across frames and lights.
    assert_eq!(r.pipelines_created(), 1);
    assert_clean(r);
}

#[test]
fn a_selector_matching_no_device_lists_what_was_found() {
    let err = ashade::Renderer::new(&ashade::RendererDesc {
        device: ashade::vk::DeviceSelector::Name("no such device".into()),
        validation: true,
    })
    .err()
    .expect("must fail");
    let text = err.to_string();
    assert!(text.contains("no such device") && text.contains("found: #0"), "{text}");
}

/// Flat shading's provoking-vertex list (each triangle's first vertex its own, carrying its
/// face values) against the de-indexed layout it replaced, three vertices per triangle: the
/// same image, byte for byte, over procedural and real meshes, distant and point lights and
/// 4× MSAA. Also: far fewer vertices.
///
/// Textured face shading is the one exception, within one 8-bit step on a few pixels: to make
/// a triangle's provoking vertex its own, the list may rotate its corners (abc → bca, the same
/// winding), and a rasteriser interpolates texture coordinates from the first corner, so they
/// move by rounding and a texel boundary can fall the other way. The flat colour itself is the
/// provoking vertex's, unchanged.
#[test]
fn provoking_vertex_flat_gives_the_de_indexed_image() {
    use ashade::shading::{Interpolation, Preset};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models");
    let mut scenes = vec![Scene::lecture_sphere(32).unwrap()];
    for p in ["spot/spot.obj", "stanford-bunny.obj", "teapot.obj"] {
        scenes.push(Scene::from_obj(&dir.join(p)).unwrap());
    }
    let mut r = renderer();
    for base in scenes {
        for variant in 0..4 {
            let mut s = base.clone();
            s.size = (128, 128);
            s.set_preset(Preset::Flat);
            match variant {
                // A point light: lit at each face's centroid, which the provoking vertex carries.
                1 => {
                    s.lights = vec![Light::Point {
                        position: DVec3::new(2.0, 3.0, 4.0),
                        color: [0.9; 3],
                        falloff: ashade::scene::Falloff::None,
                    }]
                }
                // Flat × texture: positions and texture coordinates per corner, face values once.
                2 if s.objects[0].mesh.texcoords.is_some() => {
                    s.set_preset(Preset::Textured);
                    s.objects[0].shading.interpolation = Interpolation::Face;
                }
                3 => s.samples = 4,
                _ => {}
            }
            let mut unshared = s.clone();
            unshared.objects[0].mesh = std::sync::Arc::new(s.objects[0].mesh.unshared());
            let de = r.prepare(&unshared).unwrap();
            let name = &s.objects[0].mesh.name;
            let triangles = s.triangle_count();
            assert_eq!(de.mesh_vertices(), 3 * triangles, "{name}: de-indexed");
            let a = r.draw(&de).unwrap();
            let lit = common::lit_pixels(&a);
            assert!(lit > 1000, "{name} variant {variant}: in view");
            let p = r.prepare(&s).unwrap();
            let v = p.mesh_vertices();
            assert!(
                v * 2 < de.mesh_vertices(),
                "{name}: {v} vertices for {triangles} triangles"
            );
            let b = r.draw(&p).unwrap();
            let differ = common::differing_pixels(&a, &b);
            if s.objects[0].shading.textured {
                let worst = a.rgba.iter().zip(&b.rgba).map(|(p, q)| p.abs_diff(*q)).max().unwrap();
                assert!(
                    worst <= 1 && differ * 1000 <= lit,
                    "{name} textured: {differ} pixels, {worst} steps"
                );
            } else {
                assert_eq!(differ, 0, "{name} variant {variant}: {differ} pixels differ");
            }
        }
    }
    assert_clean(r);
}

/// Octahedral 2×16-bit normals (a vertex format fed to the same `vec3` input, decoded by a
/// specialization constant) stay within 1/255 of f32 normals in every untextured mode, and the
/// validation layer accepts the two-component format for the three-component input.
#[test]
fn octahedral_normals_stay_within_one_step_of_f32() {
    use ashade::shading::Preset;
    use ashade::{NormalFormat, PrepareOptions};
    let mut r = renderer();
    for mode in [
        Preset::Flat,
        Preset::Gouraud,
        Preset::Phong,
        Preset::BlinnPhong,
        Preset::Gooch,
    ] {
        let mut s = Scene::lecture_sphere(48).unwrap();
        s.size = (160, 160);
        s.set_preset(mode);
        let frames: Vec<_> = [NormalFormat::F32, NormalFormat::Oct16]
            .into_iter()
            .map(|normals| {
                let p = r
                    .prepare_with(
                        &s,
                        PrepareOptions {
                            normals,
                            ..Default::default()
                        },
                    )
                    .unwrap();
                r.draw(&p).unwrap()
            })
            .collect();
        let worst = frames[0]
            .rgba
            .iter()
            .zip(&frames[1].rgba)
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap();
        assert!(worst <= 1, "{mode}: oct16 normals differ by {worst}/255");
        let lit = common::lit_pixels(&frames[1]);
        assert!(lit > 5000, "{mode}: the sphere is drawn ({lit} pixels)");
    }
    assert_clean(r);
}
