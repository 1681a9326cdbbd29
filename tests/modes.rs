//! Issue 3's acceptance: every preset on the canonical scene against the f64 reference, with
//! a distant and a point light; Gooch's warm and cool sides; silhouettes on the outline and
//! nowhere inside; per-vertex highlights against per-pixel ones.

mod common;

use ashade::shading::{Interpolation, Preset};
use ashade::Scene;
use common::{assert_clean, compare_with_reference, renderer};
use glam::DVec3;

fn canonical(stacks: u32) -> Scene {
    let mut s = Scene::lecture_sphere(stacks).unwrap();
    s.size = (160, 160);
    s
}

#[test]
fn every_preset_matches_the_reference_with_both_lights() {
    let mut r = renderer();
    let lights = common::both_lights(DVec3::new(2.0, 2.0, 2.0));
    for (light_name, light) in lights {
        for preset in Preset::ALL {
            let mut scene = canonical(24);
            scene.set_light(light);
            scene.set_preset(preset);
            // Silhouettes are checked on their own below; here the surface alone.
            scene.set_silhouettes(None);
            let frame = r.render(&scene).unwrap();
            let faceted = preset.shading().interpolation == Interpolation::Face;
            // ±2/255: 1 for float → UNORM rounding (Vulkan allows either way), 1 for f32
            // evaluation of pow and normalize against f64 (spec: pow inherits exp2/log2's
            // 3 ULP-class error; near a p = 32 highlight that reaches about 1/255).
            let c = compare_with_reference(&scene, &frame, 3, 2, faceted);
            println!(
                "{preset} / {light_name}: {} pixels, worst {} / 255, mean {:+.3?}",
                c.checked, c.worst, c.mean
            );
            // 160² pixels, step 3, the sphere covers ~57%: ~1600 points; face shading keeps only
            // those clear of every facet edge.
            let least = if faceted { 400 } else { 1000 };
            assert!(c.checked > least, "{preset}: only {} pixels compared", c.checked);
        }
    }
    // Two pipelines per preset, each created once: under the distant light no fragment
    // evaluates a falloff or a cone (ATTENUATED off), under the point light it does.
    assert_eq!(r.pipelines_created(), 2 * Preset::ALL.len());
    assert_clean(r);
}

#[test]
fn gooch_is_warm_on_the_lit_side_and_cool_on_the_dark_side() {
    let mut scene = canonical(32);
    scene.set_preset(Preset::Gooch);
    scene.set_silhouettes(None);
    scene.objects[0].material.color = [0.5; 3];
    let mut r = renderer();
    let f = r.render(&scene).unwrap();
    // The most and least lit pixels the camera sees (two pixels clear of the outline). With a
    // neutral grey c_r = 0.5 (as in Gooch's figures; the canonical red would tint both ends),
    // k_warm = (0.7, 0.7, 0.3) and k_cool = (0.1, 0.1, 0.5), blended by t = (1 + n·l)/2.
    let l = scene.lights[0].toward(DVec3::ZERO);
    let (mut lit, mut dark) = ((f64::MIN, [0u8; 4]), (f64::MAX, [0u8; 4]));
    for y in 2..158 {
        for x in 2..158 {
            let inside = [(0, 0), (-2, 0), (2, 0), (0, -2), (0, 2)]
                .iter()
                .all(|(dx, dy)| ashade::reference::trace_pixel(&scene, (x + dx) as u32, (y + dy) as u32).is_some());
            if !inside {
                continue;
            }
            let dir = scene.camera.ray_direction(x as f64 + 0.5, y as f64 + 0.5, 160, 160);
            let Some((_, hit)) = ashade::reference::trace_pixel(&scene, x as u32, y as u32) else {
                continue;
            };
            let n = (scene.camera.eye + dir * hit.distance).normalize();
            let nl = n.dot(l);
            if nl > lit.0 && nl < 0.9 {
                lit = (nl, f.pixel(x as u32, y as u32));
            }
            if nl < dark.0 {
                dark = (nl, f.pixel(x as u32, y as u32));
            }
        }
    }
    let (lit, dark) = (lit.1, dark.1);
    println!("gooch lit {lit:?} dark {dark:?}");
    assert!(
        lit[0] > lit[2] + 60 && lit[1] > lit[2] + 60,
        "lit side not warm: {lit:?}"
    );
    assert!(
        dark[2] > dark[0] + 20 && dark[2] > dark[1] + 20,
        "dark side not cool: {dark:?}"
    );
    assert_clean(r);
}

#[test]
fn silhouettes_draw_the_outline_and_nothing_inside() {
    let mut scene = Scene::lecture_sphere(64).unwrap();
    scene.set_preset(Preset::Gooch);
    scene.background = [0.5; 3];
    let mut r = renderer();
    let with = r.render(&scene).unwrap();
    scene.set_silhouettes(None);
    let without = r.render(&scene).unwrap();
    // The unit sphere seen from distance 3 with a 45° field of view: its contour is a circle
    // of radius tan(asin(1/3)) / tan(22.5°) · 256 ≈ 218.5 px about the centre.
    let radius = (1.0f64 / 3.0).asin().tan() / 22.5f64.to_radians().tan() * 256.0;
    let (mut on_outline, mut inside_diff, mut inside) = (0, 0, 0);
    for a in 0..360 {
        let (s, c) = (a as f64).to_radians().sin_cos();
        // Some pixel within a pixel of the contour is the line colour (black): neither the
        // grey background nor the Gooch surface is ever black.
        let (cx, cy) = ((256.0 + radius * c) as i32, (256.0 - radius * s) as i32);
        let hit =
            (-2..=2).any(|dy| (-2..=2).any(|dx| with.pixel((cx + dx) as u32, (cy + dy) as u32)[..3] == [0, 0, 0]));
        on_outline += hit as u32;
    }
    for y in 0..512u32 {
        for x in 0..512u32 {
            let d = ((x as f64 + 0.5 - 256.0).powi(2) + (y as f64 + 0.5 - 256.0).powi(2)).sqrt();
            if d < radius - 4.0 {
                inside += 1;
                inside_diff += (with.pixel(x, y) != without.pixel(x, y)) as u32;
            }
        }
    }
    println!("outline: {on_outline}/360 directions black; {inside_diff} of {inside} interior pixels changed");
    assert!(
        on_outline >= 356,
        "outline drawn in only {on_outline} of 360 directions"
    );
    assert_eq!(inside_diff, 0, "silhouette lines inside the sphere");
    assert_clean(r);
}

/// The brightest pixel of the exact per-pixel highlight, and the value each interpolation
/// gives there.
fn highlight_peak(r: &mut ashade::Renderer, stacks: u32) -> (i32, i32) {
    let mut scene = canonical(stacks);
    scene.set_preset(Preset::BlinnPhong);
    let pixel = r.render(&scene).unwrap();
    for o in &mut scene.objects {
        o.shading.interpolation = Interpolation::Vertex;
    }
    let vertex = r.render(&scene).unwrap();
    let sum = |p: [u8; 4]| p[..3].iter().map(|&c| c as i32).sum::<i32>();
    let (mut best, mut at) = (0, (0, 0));
    for y in 0..160 {
        for x in 0..160 {
            if sum(pixel.pixel(x, y)) > best {
                best = sum(pixel.pixel(x, y));
                at = (x, y);
            }
        }
    }
    (best, sum(vertex.pixel(at.0, at.1)))
}

#[test]
fn per_vertex_highlights_need_tiny_triangles() {
    // The lecture (slide 17): with colour per vertex a highlight smaller than a triangle is
    // lost; per-pixel normals keep it. Coarse: a large gap; fine: the gap closes.
    let mut r = renderer();
    let (pixel8, vertex8) = highlight_peak(&mut r, 6);
    let (pixel128, vertex128) = highlight_peak(&mut r, 96);
    println!(
        "peak (sum of RGB): 6 stacks pixel {pixel8} vertex {vertex8}; 96 stacks pixel {pixel128} vertex {vertex128}"
    );
    assert!(
        pixel8 - vertex8 > 90,
        "coarse per-vertex highlight should be much dimmer"
    );
    assert!(
        (pixel128 - vertex128).abs() < (pixel8 - vertex8) / 4,
        "fine tessellation should close the gap"
    );
    assert_clean(r);
}

#[test]
fn textured_falls_back_to_the_checker_and_refuses_meshes_without_coordinates() {
    let mut scene = canonical(16);
    scene.set_preset(Preset::Textured);
    assert!(
        scene.warnings.iter().any(|w| w.contains("checker")),
        "{:?}",
        scene.warnings
    );
    let teapot = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/teapot.obj");
    let mut t = Scene::from_obj(&teapot).unwrap();
    t.set_preset(Preset::Textured);
    let e = t.validate().unwrap_err().to_string();
    assert!(e.contains("texture coordinates"), "{e}");
}

#[test]
fn the_textured_asset_renders_with_its_mtl_texture() {
    let spot = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/spot/spot.obj");
    let mut scene = Scene::from_obj(&spot).unwrap();
    scene.size = (128, 128);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let tex = scene.objects[0].material.texture.clone().expect("map_Kd loaded");
    assert!(tex.name.ends_with("spot-uv-grid.png"));
    scene.set_preset(Preset::Textured);
    let mut r = renderer();
    let frame = r.render(&scene).unwrap();
    let c = compare_with_reference(&scene, &frame, 2, 2, false);
    println!(
        "spot textured: {} pixels, worst {}, mean {:+.3?}",
        c.checked, c.worst, c.mean
    );
    assert!(c.checked > 300, "only {} pixels", c.checked);
    assert_clean(r);
}

/// Highlight values and a two-light sum at a point where every angle is known in closed form,
/// derived here from the lecture's equations, not from any code of the crate.
///
/// The eye is on +Z and the image is 65 × 65, so the centre pixel's ray meets the unit sphere
/// at (0, 0, 1), where n = e = +Z. Light 1 comes from +Z (c₁ = 0.25): n·l = e·r = h·n = 1, the
/// peak of every highlight. Light 2 comes from (1, 0, 1)/√2 (c₂ = 0.2): n·l = 1/√2; r = −l +
/// 2(n·l)n = (−1, 0, 1)/√2, so e·r = 1/√2; h bisects the 45° between e and l, so h·n =
/// cos(π/8). With c_r = (0.4, 0.3, 0.2), c_a = 0.1, p = 20 and the Gooch defaults:
/// - Phong: c_r(c_a + c₁ + c₂/√2) + c₁ + c₂ (1/√2)^p
/// - Blinn-Phong: c_r(c_a + c₁ + c₂/√2) + c₁ + c₂ cos(π/8)^p
/// - Gooch: t = (1 + n·l₁)/2 = 1, so the warm colour (y, y, 0) + β c_r, plus the highlights
///   c₁ + c₂ (1/√2)^p
/// - the lecture's shader: Σ 0.1 cᵢ + (n·lᵢ) cᵢ + 0.5 (e·rᵢ)^32 cᵢ
///
/// Every value stays below 1, so no clamp is involved. The GPU (256 stacks, float output)
/// must match within 1.5e-3 (the highlight's
/// slope is zero at its peak, so the tessellation barely shows). The exact reference must
/// match within 1e-9, and the rasterised reference within 1e-3.
#[test]
fn highlights_and_a_two_light_sum_match_closed_forms_at_the_sphere_pole() {
    use ashade::reference::{exact, rasterize};
    use ashade::scene::{Light, OutputFormat};
    use ashade::shading::{Model, Shading};
    let mut r = renderer();
    let mut s = Scene::lecture_sphere(256).unwrap();
    s.size = (65, 65);
    s.camera.eye = DVec3::new(0.0, 0.0, 3.0);
    s.camera.target = DVec3::ZERO;
    s.camera.up = DVec3::Y;
    s.ambient = [0.1; 3];
    s.output = OutputFormat::Float;
    // The scene holds colours as f32: the closed forms take those very values.
    let f = |x: f64| x as f32 as f64;
    let (c1, c2) = (0.25, f(0.2));
    s.lights = vec![
        Light::Directional {
            direction: DVec3::Z,
            color: [c1 as f32; 3],
        },
        Light::Directional {
            direction: DVec3::new(1.0, 0.0, 1.0).normalize(),
            color: [c2 as f32; 3],
        },
    ];
    let cr = [0.4, 0.3, 0.2].map(f);
    let p = 20.0;
    {
        let m = &mut s.objects[0].material;
        m.color = cr.map(|c| c as f32);
        m.specular = [1.0; 3];
        m.shininess = p as f32;
    }
    let g = s.objects[0].material.gooch;
    let (ca, rt2) = (f(0.1), std::f64::consts::SQRT_2);
    let cos8 = (std::f64::consts::PI / 8.0).cos();
    let lambert = |k: usize| cr[k] * (ca + c1 + c2 / rt2);
    let cases: [(Model, [f64; 3]); 4] = [
        (
            Model::Phong,
            [0, 1, 2].map(|k| lambert(k) + c1 + c2 * (1.0 / rt2).powf(p)),
        ),
        (
            Model::BlinnPhong,
            [0, 1, 2].map(|k| lambert(k) + c1 + c2 * cos8.powf(p)),
        ),
        (Model::Gooch, {
            let warm = [g.y as f64, g.y as f64, 0.0];
            [0, 1, 2].map(|k| warm[k] + g.beta as f64 * cr[k] + c1 + c2 * (1.0 / rt2).powf(p))
        }),
        (Model::Lecture, {
            let v = 0.1 * (c1 + c2) + c1 + c2 / rt2 + 0.5 * (c1 + c2 * (1.0 / rt2).powi(32));
            [v; 3]
        }),
    ];
    for (model, want) in cases {
        assert!(want.iter().all(|&v| v < 1.0), "{model:?}: {want:?} would be clamped");
        s.set_shading(Shading {
            interpolation: Interpolation::Pixel,
            model,
            textured: false,
        });
        s.set_silhouettes(None);
        let gpu = r.render(&s).unwrap().float.unwrap()[32 * 65 + 32];
        let exact = exact(&s).unwrap().color[32 * 65 + 32];
        let raster = rasterize(&s).color[32 * 65 + 32];
        for k in 0..3 {
            assert!(
                (gpu[k] as f64 - want[k]).abs() < 1.5e-3,
                "{model:?} GPU {gpu:?}, closed form {want:?}"
            );
            assert!(
                (exact[k] - want[k]).abs() < 1e-9,
                "{model:?} exact {exact:?}, closed form {want:?}"
            );
            assert!(
                (raster[k] - want[k]).abs() < 1e-3,
                "{model:?} raster {raster:?}, closed form {want:?}"
            );
        }
    }
    assert_clean(r);
}
