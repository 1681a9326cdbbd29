//! The conformance-style matrix: every preset × {sphere, torus, cube, a shipped OBJ with MTL}
//! × {distant, point light}, GPU against the f64 reference rasteriser; golden images; and the
//! exact ground truth that tessellated renders converge to.
//!
//! Tolerances, and what bounds them:
//! - 4/255 per channel within 1 px, both ways (VK-GL-CTS `intThresholdPositionDeviationCompare`
//!   settings). The 1 px covers pixel centres that fall on the other side of an edge in f32
//!   than in f64 (the rasteriser's sub-pixel precision is 8 bits here: `subPixelPrecisionBits`),
//!   and line ends, which Vulkan leaves loosely specified. The 4/255: ±1 from float → UNORM
//!   rounding (either way is allowed), ±1 from f32 pow/normalize (exp2/log2 within 3 ULP,
//!   inversesqrt 2 ULP, amplified near a p = 32 highlight), and bilinear filtering with 8 bits
//!   of sub-texel precision (`subTexelPrecisionBits`), up to (255 − 128)/256 ≈ 0.5 of a step
//!   across a checker edge, on textured modes.
//! - FLIP mean below 0.01: wgpu's image tests accept 0.02–0.05 for whole-image comparisons;
//!   a correct render here measures around 0.001, and every mutation of the shaders tried so
//!   far gives more than 0.02 (see docs/testing.md).

mod common;

use std::path::Path;

use ashade::reference::{exact, rasterize};
use ashade::scene::{Light, MeshSource};
use ashade::shading::Preset;
use ashade::{Renderer, Scene};
use common::{assert_clean, assert_matches, renderer};
use glam::{DMat4, DQuat, DVec3, EulerRot};

const SIZE: (u32, u32) = (128, 128);

fn asset(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(rel)
}

/// The canonical scene with its sphere replaced by `shape`.
fn shape_scene(shape: &str) -> Scene {
    let mut scene = match shape {
        "spot" => Scene::from_obj(&asset("models/spot/spot.obj")).unwrap(),
        _ => Scene::lecture_sphere(24).unwrap(),
    };
    scene.size = SIZE;
    let o = &mut scene.objects[0];
    match shape {
        "torus" => {
            o.source = MeshSource::Torus { segments: 16 };
            o.mesh = std::sync::Arc::new(ashade::mesh::torus(16).unwrap());
            // Scaled to stay inside the frame: the position deviation cannot look past the
            // image border, where a sliver of a facet covered in f32 but not in f64 has no
            // neighbour to match.
            let r = DQuat::from_rotation_x(40f64.to_radians());
            o.transform = DMat4::from_scale_rotation_translation(DVec3::splat(0.8), r, DVec3::ZERO);
        }
        "cube" => {
            o.source = MeshSource::Cube;
            o.mesh = std::sync::Arc::new(ashade::mesh::cube());
            let r = DQuat::from_euler(EulerRot::ZYX, 0.0, 35f64.to_radians(), 25f64.to_radians());
            o.transform = DMat4::from_scale_rotation_translation(DVec3::splat(0.7), r, DVec3::ZERO);
        }
        _ => {}
    }
    scene
}

fn lights(scene: &Scene) -> [(&'static str, Light); 2] {
    // The point light sits up, right and in front of the target, each offset the eye's distance.
    let target = scene.camera.target;
    let d = (scene.camera.eye - target).length();
    common::both_lights(target + DVec3::new(1.0, 1.0, 1.0) * d)
}

fn run_matrix(r: &mut Renderer, shape: &str) {
    for preset in Preset::ALL {
        for (light_name, light) in lights(&shape_scene(shape)) {
            let mut scene = shape_scene(shape);
            scene.set_light(light);
            scene.set_preset(preset);
            let frame = r.render(&scene).unwrap();
            let reference = rasterize(&scene).to_rgb8();
            let name = format!("{shape}-{preset}-{light_name}");
            assert_matches(&name, &frame.to_rgb8(), &reference, 4, 1, 0.01);
        }
    }
}

#[test]
fn matrix_sphere() {
    let mut r = renderer();
    run_matrix(&mut r, "sphere");
    assert_clean(r);
}

#[test]
fn matrix_torus() {
    let mut r = renderer();
    run_matrix(&mut r, "torus");
    assert_clean(r);
}

#[test]
fn matrix_cube() {
    let mut r = renderer();
    run_matrix(&mut r, "cube");
    assert_clean(r);
}

#[test]
fn matrix_obj_with_mtl() {
    let mut r = renderer();
    run_matrix(&mut r, "spot");
    assert_clean(r);
}

/// Golden images: a handful of renders kept in tests/golden/. `ASHADE_BLESS=1 cargo test
/// --test conformance golden` rewrites them; a missing one fails.
#[test]
fn golden_images() {
    let bless = std::env::var("ASHADE_BLESS").is_ok_and(|v| v == "1");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let mut r = renderer();
    let cases: [(&str, &str, Preset); 5] = [
        ("sphere-flat", "sphere", Preset::Flat),
        ("sphere-phong", "sphere", Preset::Phong),
        ("sphere-gooch", "sphere", Preset::Gooch),
        ("torus-blinn-phong", "torus", Preset::BlinnPhong),
        ("spot-textured", "spot", Preset::Textured),
    ];
    for (name, shape, preset) in cases {
        let mut scene = shape_scene(shape);
        scene.set_preset(preset);
        let actual = r.render(&scene).unwrap().to_rgb8();
        let path = dir.join(format!("{name}.png"));
        if bless {
            std::fs::create_dir_all(&dir).unwrap();
            ashade::Frame::from_rgb8(&actual).save_png(&path).unwrap();
            println!("blessed {}", path.display());
            continue;
        }
        let golden = image::open(&path)
            .unwrap_or_else(|e| {
                panic!(
                    "golden {} missing or unreadable ({e}); run ASHADE_BLESS=1",
                    path.display()
                )
            })
            .to_rgb8();
        // llvmpipe is deterministic on one machine but not bit-identical across CPUs (its
        // LLVM code generation follows the host's vector width): 2/255 within 1 px.
        assert_matches(&format!("golden-{name}"), &actual, &golden, 2, 1, 0.005);
    }
    assert_clean(r);
}

/// The exact surfaces are what tessellation converges to: for per-pixel shading the error
/// against the exact image falls as the sphere is refined, and at 256 stacks is within the
/// 8-bit rounding.
#[test]
fn tessellated_renders_converge_to_the_exact_surface() {
    let mut r = renderer();
    for preset in [Preset::Flat, Preset::Gouraud, Preset::Phong, Preset::Gooch] {
        let mut last = f64::INFINITY;
        let mut figures = Vec::new();
        for stacks in [8, 32, 128] {
            let mut scene = shape_scene("sphere");
            scene.set_preset(preset);
            scene.set_silhouettes(None);
            scene.set_tessellation(stacks).unwrap();
            let truth = exact(&scene).expect("a sphere has an exact surface");
            let prepared = r.prepare(&scene).unwrap();
            let frame = r
                .draw_with(
                    &prepared,
                    ashade::DrawOptions {
                        coverage: true,
                        ..Default::default()
                    },
                )
                .unwrap();
            let actual = ashade::metrics::to_linear(&frame.to_rgb8());
            let covered = frame.covered.clone().unwrap();
            let s =
                ashade::metrics::error_stats(SIZE.0, SIZE.1, &actual, &truth.color, Some((&covered, &truth.covered)));
            figures.push(format!("{stacks}: RMSE {:.5}", s.rmse));
            assert!(
                s.rmse < last,
                "{preset}: error grew at {stacks} stacks ({})",
                figures.join(", ")
            );
            last = s.rmse;
        }
        println!("{preset} against the exact sphere: {}", figures.join(", "));
        if preset != Preset::Flat {
            assert!(last < 1.0 / 255.0, "{preset} at 128 stacks: RMSE {last}");
        }
    }
    let mut torus = shape_scene("torus");
    torus.set_preset(Preset::Phong);
    torus.set_tessellation(96).unwrap();
    let truth = exact(&torus).unwrap();
    let frame = r.render(&torus).unwrap();
    let s = ashade::metrics::error_stats(
        SIZE.0,
        SIZE.1,
        &ashade::metrics::to_linear(&frame.to_rgb8()),
        &truth.color,
        None,
    );
    println!("torus phong at 96 segments against the exact torus: {s}");
    assert!(s.rmse < 0.02, "torus: {s}");
    assert_clean(r);
}
