//! What the output options do to the pixels: MSAA against a supersampled exact image, sRGB
//! encoding against its formula, and the vertex-cache reorder of an OBJ changing nothing.

#[path = "../../tests/common/mod.rs"]
mod common;

use ashade::metrics::{srgb_encode, unorm8};
use ashade::reference::exact_supersampled;
use ashade::scene::OutputFormat;
use ashade::shading::Preset;
use ashade::{Renderer, Scene};
use common::{assert_clean, renderer};
use glam::DVec3;

fn float_image(r: &mut Renderer, s: &Scene) -> Vec<DVec3> {
    let mut s = s.clone();
    s.output = OutputFormat::Float;
    let f = r.render(&s).unwrap();
    f.float
        .unwrap()
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64).clamp(DVec3::ZERO, DVec3::ONE))
        .collect()
}

fn errors(a: &[DVec3], b: &[DVec3]) -> (f64, f64) {
    let (mut sum, mut max) = (0.0, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        let d = (*x - *y).abs();
        sum += d.length_squared();
        max = max.max(d.max_element());
    }
    ((sum / (3 * a.len()) as f64).sqrt(), max)
}

/// 4× MSAA against the exact sphere box-filtered over 8 × 8 points per pixel.
/// - Inside the outline MSAA shades once per pixel, at its centre, as 1× does, so there it
///   is held to the exact image at the centres: the error is the tessellation's, below one
///   8-bit step.
/// - On the outline a pixel's coverage becomes k/4 instead of 0 or 1. The error of a
///   straight edge's coverage over N well-spread samples falls as 1/√N on average, so the
///   image RMSE must fall to at most half of 1×'s. The worst pixel (coverage off by up to
///   about half a pixel where the edge runs along the sample pattern) must fall to at most
///   0.6 of 1×'s worst, which is a whole pixel's contrast.
#[test]
fn msaa_4x_converges_toward_the_supersampled_exact_image() {
    let mut r = renderer();
    assert!(
        r.supported_sample_counts().contains(&4),
        "every Vulkan device offers 4x colour and depth"
    );
    for preset in [Preset::Phong, Preset::BlinnPhong, Preset::Gooch] {
        let mut s = Scene::lecture_sphere(128).unwrap();
        s.size = (96, 96);
        s.set_preset(preset);
        let truth = exact_supersampled(&s, 8).unwrap();
        let centres = exact_supersampled(&s, 1).unwrap().color;
        let (w, h) = (96usize, 96usize);
        // Pixels whose 3 × 3 neighbourhood the exact surface covers at every centre.
        let interior: Vec<bool> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                (-1..=1).all(|dy| {
                    (-1..=1).all(|dx| {
                        let (u, v) = (x + dx, y + dy);
                        u >= 0 && v >= 0 && u < w as i64 && v < h as i64 && truth.covered[v as usize * w + u as usize]
                    })
                })
            })
            .collect();
        assert!(interior.iter().filter(|&&c| c).count() > 2000);
        let mut stats = Vec::new();
        for samples in [1, 4] {
            s.samples = samples;
            let img = float_image(&mut r, &s);
            let (rmse, max) = errors(&img, &truth.color);
            let inside = img
                .iter()
                .zip(&centres)
                .zip(&interior)
                .filter(|(_, &i)| i)
                .map(|((a, b), _)| (*a - *b).abs().max_element())
                .fold(0.0, f64::max);
            println!("{preset:?} {samples}x: RMSE {rmse:.5}, worst {max:.4}, worst inside {inside:.5}");
            assert!(
                inside <= 1.0 / 255.0,
                "{preset:?} {samples}x: {inside} inside the outline"
            );
            stats.push((rmse, max));
        }
        let [(rmse1, max1), (rmse4, max4)] = stats[..] else {
            unreachable!()
        };
        assert!(
            rmse4 <= 0.5 * rmse1,
            "{preset:?}: RMSE {rmse4} at 4x against {rmse1} at 1x"
        );
        assert!(
            max4 <= 0.6 * max1,
            "{preset:?}: worst {max4} at 4x against {max1} at 1x"
        );
    }
    assert_clean(r);
}

/// `--srgb` stores round(255 srgb(clamp(c))) of the very colour the float attachment holds.
/// Vulkan leaves the encoder's rounding to the device within its precision rules, so one
/// step either way is allowed; the test also checks that the encoding really happened
/// (mid-tones move by many steps from the UNORM image).
#[test]
fn srgb_output_is_the_srgb_formula_of_the_linear_colour() {
    let mut r = renderer();
    let mut s = Scene::lecture_sphere(48).unwrap();
    s.size = (80, 64);
    s.set_preset(Preset::BlinnPhong);
    s.background = [0.2, 0.02, 0.5];
    let linear = float_image(&mut r, &s);
    s.output = OutputFormat::Srgb;
    let srgb = r.render(&s).unwrap().to_rgb8();
    s.output = OutputFormat::Unorm;
    let unorm = r.render(&s).unwrap().to_rgb8();
    let (mut worst, mut moved) = (0i32, 0usize);
    for (i, c) in linear.iter().enumerate() {
        let (x, y) = ((i % 80) as u32, (i / 80) as u32);
        for k in 0..3 {
            let want = unorm8(srgb_encode(c[k])) as i32;
            let got = srgb.get_pixel(x, y)[k] as i32;
            worst = worst.max((got - want).abs());
            moved += (got - unorm.get_pixel(x, y)[k] as i32 > 20) as usize;
        }
    }
    assert!(worst <= 1, "an sRGB value {worst} steps from the formula");
    assert!(
        moved > 1000,
        "only {moved} channels brighter than UNORM by 20 steps: not encoded?"
    );
    assert_clean(r);
}

/// The vertex-cache and fetch reorder renumbers vertices and reorders triangles, but keeps
/// each triangle's corners in order and every value bit for bit: each pixel centre is still
/// covered by the same triangle with the same plane equations. So file order and reordered
/// give the same bytes, in every mode, with silhouettes, and at 4× MSAA.
#[test]
fn reordered_and_file_order_obj_renders_are_byte_identical() {
    let mut r = renderer();
    let root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/models");
    for name in ["fandisk.obj", "spot/spot.obj", "teapot.obj"] {
        let path = root.join(name);
        let base = Scene::from_obj(&path).unwrap();
        let [file_order, reordered] = [false, true].map(|optimize| {
            let mut s = base.clone();
            let mesh = ashade::mesh::load_obj(
                &path,
                &ashade::mesh::ObjOptions {
                    reorder: Some(optimize),
                    policy: None,
                },
            )
            .unwrap()
            .mesh;
            s.objects[0].mesh = std::sync::Arc::new(mesh);
            s.size = (160, 120);
            s
        });
        assert_ne!(
            file_order.objects[0].mesh.indices, reordered.objects[0].mesh.indices,
            "{name}"
        );
        assert_same_bytes_in_every_mode(&mut r, &file_order, &reordered, name);
    }
    assert_clean(r);
}

/// Renders `a` and `b` in every mode (textured only where they have texture coordinates),
/// with silhouettes, at 1× and 4×, and asserts the same bytes each time.
fn assert_same_bytes_in_every_mode(r: &mut ashade::Renderer, a: &Scene, b: &Scene, name: &str) {
    for preset in Preset::ALL {
        if preset == Preset::Textured && a.objects[0].mesh.texcoords.is_none() {
            continue;
        }
        for samples in [1, 4] {
            let mut frame = |s: &Scene| {
                let mut s = s.clone();
                s.set_preset(preset);
                s.set_silhouettes(Some(Default::default()));
                s.samples = samples;
                r.render(&s).unwrap().rgba
            };
            let (fa, fb) = (frame(a), frame(b));
            let differ = fa.chunks(4).zip(fb.chunks(4)).filter(|(p, q)| p != q).count();
            assert_eq!(differ, 0, "{name} {preset:?} {samples}x: {differ} pixels differ");
        }
    }
}

/// The procedural solids as built (quads in tiles) against reordered for the vertex cache
/// (meshoptimizer): the same triangles with the same corners in another order, so the same
/// bytes in every mode, with silhouettes and at 4× MSAA.
#[test]
fn reordered_solids_render_byte_identical() {
    let mut r = renderer();
    for solid in ["sphere", "torus"] {
        let [rows, tiles] = [true, false].map(|reorder| {
            let mut s = Scene::lecture_sphere(2).unwrap();
            let mut mesh = match solid {
                "sphere" => ashade::mesh::uv_sphere(24).unwrap(),
                _ => {
                    s.camera.eye = glam::DVec3::new(0.0, 1.5, 3.0);
                    ashade::mesh::torus(20).unwrap()
                }
            };
            if reorder {
                mesh.optimize();
            }
            s.objects[0].mesh = std::sync::Arc::new(mesh);
            s.size = (160, 120);
            s
        });
        let (a, b) = (&rows.objects[0].mesh, &tiles.objects[0].mesh);
        assert_eq!(a.triangle_count(), b.triangle_count());
        assert_ne!(a.indices, b.indices, "{solid}: the orders differ");
        // Each triangle's corners, as positions, in the same cyclic order.
        let corners = |m: &ashade::mesh::Mesh| {
            let mut t: Vec<[[u32; 3]; 3]> = (0..m.triangle_count())
                .map(|k| m.triangle(k).map(|i| m.positions[i].map(f32::to_bits)))
                .collect();
            t.sort();
            t
        };
        assert_eq!(corners(a), corners(b), "{solid}: the same triangles");
        assert_same_bytes_in_every_mode(&mut r, &rows, &tiles, solid);
    }
    assert_clean(r);
}

/// `--passes color,depth,depth-ray` writes the PNG and OpenEXR `Z` channels beside it whose
/// values are the distance along the view axis (`depth`) and along the pixel's ray
/// (`depth-ray`) to the drawn mesh — the reference's ray-cast of the same triangles — within
/// 1e-5 wherever the surface is not steep, through a perspective, an orthographic and an
/// off-centre intrinsic camera (principal point 10 px right and 6.5 px above the centre), and
/// +inf where nothing is drawn.
#[test]
fn the_depth_pass_is_the_meshs_distance_along_the_view_axis_in_an_exr_beside_the_png() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("depth-pass");
    std::fs::create_dir_all(&dir).unwrap();
    let off_centre = "fx = 52.0\nfy = 47.0\ncx = 34.0\ncy = 13.5\n";
    for (name, camera) in [
        ("perspective", ""),
        ("orthographic", "ortho = 1.3\n"),
        ("off-centre", off_centre),
    ] {
        let scene_path = dir.join(format!("{name}.toml"));
        let toml = format!(
            "[output]\nsize = [48, 40]\n[camera]\neye = [0.4, 0.3, 3.0]\ntarget = [0.0, 0.0, 0.0]\n{camera}\
             [[object]]\nmesh = \"torus\"\nstacks = 24\nrotate = [40.0, 0.0, 0.0]\n"
        );
        std::fs::write(&scene_path, toml).unwrap();
        let png = dir.join(format!("{name}.png"));
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashade"))
            .args(["render", "--passes", "color,depth,depth-ray", "-o"])
            .arg(&png)
            .arg(&scene_path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(png.exists());
        let exr = dir.join(format!("{name}-depth.exr"));
        let layer = exr::prelude::read_first_flat_layer_from_file(&exr).unwrap();
        let z = &layer.layer_data.channel_data.list[0];
        assert_eq!(z.name.to_string(), "Z");
        let depth: Vec<f32> = z.sample_data.values_as_f32().collect();
        let ray_exr = dir.join(format!("{name}-depth-ray.exr"));
        let ray_layer = exr::prelude::read_first_flat_layer_from_file(&ray_exr).unwrap();
        let ray_depth: Vec<f32> = ray_layer.layer_data.channel_data.list[0]
            .sample_data
            .values_as_f32()
            .collect();
        let scene = Scene::load(&scene_path).unwrap();
        let (w, h) = scene.size;
        let forward = (scene.camera.target - scene.camera.eye).normalize();
        let (mut hits, mut worst, mut edge) = (0, 0.0f64, 0);
        for y in 0..h {
            for x in 0..w {
                let got = depth[(y * w + x) as usize] as f64;
                let (origin, dir) = scene.camera.ray(x as f64 + 0.5, y as f64 + 0.5, w, h);
                match ashade::reference::trace_pixel(&scene, x, y) {
                    Some((_, hit)) => {
                        // The eye-plane distance of the hit point.
                        let want = (origin + dir * hit.distance - scene.camera.eye).dot(forward);
                        // Where the surface is steep (a grazing view, or a crease), the
                        // vertices' snap to the sub-pixel grid moves depth more than 1e-5:
                        // those pixels are not held to it.
                        let at = |dx: i64, dy: i64| {
                            let (u, v) = (x as i64 + dx, y as i64 + dy);
                            let inside = (0..w as i64).contains(&u) && (0..h as i64).contains(&v);
                            inside.then(|| depth[(v * w as i64 + u) as usize] as f64)
                        };
                        let flat = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                            .iter()
                            .all(|&(dx, dy)| at(dx, dy).is_some_and(|n| (n - got).abs() < 0.01 * got));
                        if got.is_finite() {
                            hits += 1;
                            if flat {
                                worst = worst.max((got - want).abs() / want);
                                let along_ray = ray_depth[(y * w + x) as usize] as f64;
                                worst = worst.max((along_ray - hit.distance).abs() / hit.distance);
                            }
                        } else {
                            edge += 1;
                        }
                    }
                    None if got.is_finite() => edge += 1,
                    None => {
                        assert!(got.is_infinite() && got > 0.0, "background is +inf");
                        assert!(ray_depth[(y * w + x) as usize] == f32::INFINITY);
                    }
                }
            }
        }
        assert!(hits > 300, "{name}: the torus is in view ({hits} pixels)");
        assert!(worst < 1e-5, "{name}: depth {worst} from the mesh's");
        // Pixel centres on an edge may fall either side of it (the f32 rasteriser's snap).
        assert!(edge * 50 < hits, "{name}: {edge} pixels covered on one side only");
    }
}

/// A sphere and a squashed torus side by side, partly overlapping in view, 64 × 48.
fn two_objects() -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("normal-id-pass");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("two.toml");
    std::fs::write(
        &path,
        "[output]\nsize = [64, 48]\n[camera]\neye = [0.3, 0.8, 4.0]\ntarget = [0.0, 0.0, 0.0]\n\
         [[object]]\nmesh = \"sphere\"\nstacks = 24\ntranslate = [-0.6, 0.0, 0.0]\n\
         [[object]]\nmesh = \"torus\"\nstacks = 24\ntranslate = [0.7, 0.0, 0.5]\nrotate = [70.0, 20.0, 0.0]\n\
         scale = [1.0, 0.6, 1.0]\n",
    )
    .unwrap();
    path
}

/// The normal and id passes come from the same draw as the colour: each pixel's id is the
/// index of the object the reference's ray-cast hits there (u32::MAX on the background), and
/// its normal the one the mode lights with — the face's for flat shading, the interpolated
/// vertex normal otherwise — in world space, within 1e-3: the vertices' snap to the
/// sub-pixel grid shifts the interpolation by up to about 1/256 pixel, over which these coarse
/// meshes' normals turn by some 1e-4. Pixel centres within that snap of an edge may fall
/// either side of it; only those may differ, and fewer than one in fifty. The colour is the colour-only frame's, byte for byte.
#[test]
fn normal_and_id_passes_match_the_reference_hit_in_every_mode() {
    let path = two_objects();
    let mut r = renderer();
    for preset in [Preset::Flat, Preset::Gouraud, Preset::Phong, Preset::Gooch] {
        let mut scene = Scene::load(&path).unwrap();
        scene.set_preset(preset);
        let p = r.prepare(&scene).unwrap();
        let options = ashade::DrawOptions {
            normal: true,
            id: true,
            ..Default::default()
        };
        let frame = r.draw_with(&p, options).unwrap();
        let plain = r.draw(&p).unwrap();
        drop(p);
        assert_eq!(frame.rgba, plain.rgba, "{preset:?}: the passes changed the colour");
        let (ids, normals) = (frame.ids.unwrap(), frame.normal.unwrap());
        let (w, h) = scene.size;
        let (mut hits, mut edge, mut worst, mut seen) = (0, 0, 0.0f64, [0; 2]);
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let n = DVec3::from_array(std::array::from_fn(|c| normals[3 * i + c] as f64));
                let Some((k, hit)) = ashade::reference::trace_pixel(&scene, x, y) else {
                    if ids[i] == u32::MAX {
                        assert_eq!(n, DVec3::ZERO, "{preset:?}: background normal at ({x}, {y})");
                    } else {
                        edge += 1;
                    }
                    continue;
                };
                hits += 1;
                if ids[i] != k as u32 {
                    edge += 1;
                    continue;
                }
                seen[k] += 1;
                let o = &scene.objects[k];
                let to_world = o.normal_matrix().unwrap();
                // Each vertex's normal is taken to the world and normalised, then interpolated.
                let world = |n: DVec3| (to_world * n).normalize();
                let want = match preset {
                    Preset::Flat => world(o.mesh.face_normal(hit.triangle).unwrap()),
                    _ => (o.mesh.triangle(hit.triangle).iter().zip(hit.bary))
                        .map(|(&v, b)| world(DVec3::from_array(o.mesh.normals[v].map(f64::from))) * b)
                        .sum::<DVec3>()
                        .normalize(),
                };
                // The triangle the GPU drew may be a neighbour where the centre is on an edge.
                if (n - want).length() > 1e-2 {
                    edge += 1;
                } else {
                    worst = worst.max((n - want).length());
                }
            }
        }
        println!("{preset:?}: {hits} covered, {edge} on an edge, normal error {worst:.2e}");
        assert!(
            seen.iter().all(|&c| c > 200),
            "{preset:?}: both objects in view ({seen:?})"
        );
        assert!(
            edge * 50 < hits,
            "{preset:?}: {edge} pixels differ from the reference's hit"
        );
        assert!(worst < 1e-3, "{preset:?}: a normal {worst} from the reference's");
    }
    assert_clean(r);
}

/// `--passes normal,id` writes the frame's normal pass as an OpenEXR file (R, G, B = x, y, z)
/// and its id pass as a 16-bit PNG (background 65535), holding exactly the library's values;
/// `--float` writes the unclamped colour, the float attachment's values, as an OpenEXR file.
#[test]
fn the_cli_writes_normal_id_and_float_colour_files_with_the_frames_values() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("pass-files");
    std::fs::create_dir_all(&dir).unwrap();
    let scene_path = dir.join("two.toml");
    std::fs::write(
        &scene_path,
        "[output]\nsize = [40, 32]\n[camera]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n[[light]]\ntype = \"directional\"\ndirection = [1.0, 1.0, 1.0]\ncolor = [1.6, 1.6, 1.6]\n[[object]]\nmesh = \"sphere\"\nstacks = 16\n\
         translate = [-0.7, 0.0, 0.0]\n[[object]]\nmesh = \"sphere\"\nstacks = 16\ntranslate = [0.7, 0.0, 0.0]\n",
    )
    .unwrap();
    let png = dir.join("two.png");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashade"))
        .args(["render", "--float", "--passes", "color,normal,id", "-o"])
        .arg(&png)
        .arg(&scene_path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut scene = Scene::load(&scene_path).unwrap();
    scene.output = OutputFormat::Float;
    let mut r = renderer();
    let p = r.prepare(&scene).unwrap();
    let options = ashade::DrawOptions {
        normal: true,
        id: true,
        ..Default::default()
    };
    let frame = r.draw_with(&p, options).unwrap();
    drop(p);
    assert_clean(r);
    let channels = |path: &std::path::Path| -> Vec<(String, Vec<f32>)> {
        let layer = exr::prelude::read_first_flat_layer_from_file(path).unwrap();
        (layer.layer_data.channel_data.list.iter())
            .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
            .collect()
    };
    let interleave = |c: &[(String, Vec<f32>)]| -> Vec<f32> {
        let names: Vec<&str> = c.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["B", "G", "R"], "channels are stored sorted");
        (0..c[0].1.len())
            .flat_map(|i| [c[2].1[i], c[1].1[i], c[0].1[i]])
            .collect()
    };
    assert_eq!(Some(interleave(&channels(&dir.join("two-normal.exr")))), frame.normal);
    let colour = interleave(&channels(&dir.join("two.exr")));
    let raw: Vec<f32> = frame.float.unwrap().iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
    assert_eq!(colour, raw);
    assert!(colour.iter().any(|&c| c > 1.0), "the float colour is unclamped");
    let ids = image::open(dir.join("two-id.png")).unwrap().into_luma16();
    let want: Vec<u16> = frame.ids.unwrap().iter().map(|&i| i.min(65535) as u16).collect();
    assert_eq!(ids.into_raw(), want);
    assert!(want.contains(&0) && want.contains(&1) && want.contains(&65535));
}

/// At 4× MSAA the passes come from the same multisampled draw, on two tilted squares (each
/// one plane, one normal): the colour is the colour-only frame's byte for byte; inside a
/// square (a 3 × 3 neighbourhood of one object at one sample) normal, id and depth are the
/// single-sample frame's — the fragment is shaded once at the pixel centre — and on an
/// outline the normal is the square's (the resolve's mean of it and the background's 0, made
/// unit length again), the id and depth one sample's: a square seen nearby, or the background.
#[test]
fn multisampled_passes_resolve_normal_and_take_one_samples_id_and_depth() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("msaa-passes");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("squares.toml");
    std::fs::write(
        &path,
        "[output]\nsize = [64, 48]\nsamples = 4\n[camera]\neye = [0.0, 0.5, 4.0]\ntarget = [0.0, 0.0, 0.0]\n\
         [[object]]\nmesh = \"plane\"\ntranslate = [-1.1, 0.0, 0.0]\nrotate = [70.0, 25.0, 0.0]\n\
         [[object]]\nmesh = \"plane\"\ntranslate = [1.0, 0.2, -0.5]\nrotate = [80.0, -30.0, 10.0]\n",
    )
    .unwrap();
    let mut scene = Scene::load(&path).unwrap();
    scene.set_preset(Preset::Phong);
    let mut r = renderer();
    let options = ashade::DrawOptions {
        depth: true,
        normal: true,
        id: true,
        ..Default::default()
    };
    let p = r.prepare(&scene).unwrap();
    let four = r.draw_with(&p, options).unwrap();
    assert_eq!(four.rgba, r.draw(&p).unwrap().rgba, "the passes changed the colour");
    drop(p);
    scene.samples = 1;
    let p = r.prepare(&scene).unwrap();
    let one = r.draw_with(&p, options).unwrap();
    drop(p);
    assert_clean(r);
    let (w, h) = (scene.size.0 as i64, scene.size.1 as i64);
    let (ids1, ids4) = (one.ids.as_ref().unwrap(), four.ids.as_ref().unwrap());
    let (n1, n4) = (one.normal.as_ref().unwrap(), four.normal.as_ref().unwrap());
    let (d1, d4) = (one.depth_ndc.as_ref().unwrap(), four.depth_ndc.as_ref().unwrap());
    let normal_of = |n: &[f32], i: usize| glam::Vec3::from_slice(&n[3 * i..3 * i + 3]);
    // Each square's one normal, from the single-sample frame.
    let square = |k: u32| {
        (0..ids1.len())
            .find(|&i| ids1[i] == k)
            .map(|i| normal_of(n1, i))
            .unwrap()
    };
    let (mut inside, mut outline) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let near: Vec<u32> = (-1..=1)
                .flat_map(|dy| (-1..=1).map(move |dx| (x + dx, y + dy)))
                .filter(|(u, v)| (0..w).contains(u) && (0..h).contains(v))
                .map(|(u, v)| ids1[(v * w + u) as usize])
                .collect();
            let (n, id) = (normal_of(n4, i), ids4[i]);
            if near.len() == 9 && near.iter().all(|&k| k == ids1[i]) {
                inside += 1;
                assert_eq!(id, ids1[i], "id at ({x}, {y})");
                assert!((d4[i] - d1[i]).abs() <= 1e-6 * d1[i], "depth at ({x}, {y})");
                assert!((n - normal_of(n1, i)).length() < 1e-6, "normal at ({x}, {y})");
            } else {
                outline += 1;
                // An outline's sample may show the background even where no pixel centre does.
                assert!(
                    id == u32::MAX || near.contains(&id),
                    "id {id} at ({x}, {y}) is none seen nearby"
                );
                assert_eq!(id == u32::MAX, d4[i] == 0.0, "id and depth from one sample");
                // Some sample of the pixel shows a square: the mean of its normal and the
                // background's zeros, renormalised, is that normal.
                let seen: Vec<u32> = near.iter().copied().filter(|&k| k != u32::MAX).collect();
                if n != glam::Vec3::ZERO {
                    assert!(
                        seen.iter().any(|&k| (n - square(k)).length() < 1e-5),
                        "normal {n} at ({x}, {y}) is no square's"
                    );
                }
            }
        }
    }
    assert!(
        inside > 1500 && outline > 100,
        "{inside} inside, {outline} on an outline"
    );
}

/// TOML intrinsics: fx, fy, cx and cy go together, in pixels of `[output] size`, so another
/// `--size` scales them: a 48×40 file rendered at 96×80 is the same image as its intrinsics
/// doubled at 96×80. Passes beyond colour are refused for a sequence.
#[test]
fn toml_intrinsics_go_together_and_scale_with_the_size() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("toml-intrinsics");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = |k: f64, size: u32, lens: &str| {
        let lens = if lens.is_empty() {
            format!(
                "fx = {}\nfy = {}\ncx = {}\ncy = {}",
                40.0 * k,
                40.0 * k,
                30.0 * k,
                16.0 * k
            )
        } else {
            lens.to_string()
        };
        format!(
            "[output]\nsize = [{}, {}]\n[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n{lens}\n\
             [[object]]\nmesh = \"sphere\"\nstacks = 24\nmode = \"phong\"\n",
            48 * size,
            40 * size
        )
    };
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let e = Scene::load(&write("alone.toml", scene(1.0, 1, "fx = 40.0")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("fx, fy, cx and cy go together"), "{e}");
    let render = |path: &std::path::Path, png: &str, extra: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashade"))
            .args(["render", "--quiet", "-o"])
            .arg(dir.join(png))
            .args(extra)
            .arg(path)
            .output()
            .unwrap();
        (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let small = write("small.toml", scene(1.0, 1, ""));
    assert_eq!(render(&small, "scaled.png", &["--size", "96x80"]).0, Some(0));
    assert_eq!(render(&write("big.toml", scene(2.0, 2, "")), "big.png", &[]).0, Some(0));
    let (a, b) = (
        std::fs::read(dir.join("scaled.png")).unwrap(),
        std::fs::read(dir.join("big.png")).unwrap(),
    );
    assert!(a == b, "the scaled intrinsics and the doubled ones differ");
    let (code, err) = render(&small, "seq-{}.png", &["--turntable", "2", "--passes", "color,depth"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("passes") && !dir.join("seq-0.png").exists(), "{err}");
}
