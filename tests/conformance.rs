//! The conformance suite: the library's case list (`ashade::conform::cases`, the very list
//! `ashade conform` runs) — every preset × {sphere, torus, cube, Spot (OBJ + MTL + texture)} ×
//! {distant, point, two lights}, MSAA at each sample count the device offers, UNORM and sRGB
//! outputs, and the extremes with a reference image; and the exact ground truth that
//! tessellated renders converge to. (The golden images, renders of an earlier build, are
//! regression checks and live in tests/golden.rs.)
//!
//! Tolerances, and what bounds them (stated again in `ashade::conform`, docs/conformance.md):
//! - 4/255 per channel within 1 px, both ways (VK-GL-CTS `intThresholdPositionDeviationCompare`
//!   settings), plus edge leeway: a pixel centre within 2^-subPixelPrecisionBits + 2^-10 px of
//!   an edge may show either side (the device snaps vertices to that grid), so the reference
//!   lists what each such pixel may show. The 1 px covers line ends, which Vulkan leaves
//!   loosely specified, and features that move by a pixel. The 4/255: ±1 from float → UNORM
//!   rounding (either way is allowed), ±1 from f32 pow/normalize (exp2/log2 within 3 ULP,
//!   inversesqrt 2 ULP, amplified near a p = 32 highlight), and bilinear filtering with 8 bits
//!   of sub-texel precision (`subTexelPrecisionBits`), up to (255 − 128)/256 ≈ 0.5 of a step
//!   across a checker edge, on textured modes.
//! - FLIP mean below 0.01: wgpu's image tests accept 0.02–0.05 for whole-image comparisons;
//!   a correct render here measures around 0.001, and every mutation of the shaders tried so
//!   far gives more than 0.02 (see docs/testing.md).

mod common;

use ashade::conform::{self, Shape, Status};
use ashade::reference::exact;
use ashade::shading::Preset;
use common::{assert_clean, renderer};

const SIZE: (u32, u32) = (128, 128);

/// Runs the library's cases whose names `select` picks (the same list as `ashade conform`)
/// and fails on any Fail, with its images written as every comparison failure's are.
fn run_cases(select: impl Fn(&str) -> bool) {
    let mut r = renderer();
    let (mut ran, mut failures) = (0, Vec::new());
    for case in conform::cases().into_iter().filter(|c| select(&c.name)) {
        let o = case.run(&mut r).unwrap_or_else(|e| panic!("{}: {e}", case.name));
        println!("{} ... {:?} ({})", case.name, o.status, o.detail);
        if let (Status::Fail, Some([expected, actual, difference])) = (&o.status, &o.images) {
            let images = common::write_failure(&case.name, expected, actual, difference);
            failures.push(format!("{}: {} ({}); {images}", case.name, o.detail, case.tolerance()));
        }
        ran += 1;
    }
    assert!(ran > 0, "no case selected");
    assert!(failures.is_empty(), "failed:\n{}", failures.join("\n"));
    assert_clean(r);
}

fn in_matrix(shape: &'static str) -> impl Fn(&str) -> bool {
    move |name| name.starts_with("matrix.") && name.split('.').nth(2) == Some(shape)
}

#[test]
fn matrix_sphere() {
    run_cases(in_matrix("sphere"));
}

#[test]
fn matrix_torus() {
    run_cases(in_matrix("torus"));
}

#[test]
fn matrix_cube() {
    run_cases(in_matrix("cube"));
}

#[test]
fn matrix_obj_with_mtl() {
    run_cases(in_matrix("spot"));
}

#[test]
fn msaa_outputs_and_extremes() {
    run_cases(|name| !name.starts_with("matrix."));
}

#[test]
fn the_tests_above_run_every_case_of_the_list() {
    let shapes = ["sphere", "torus", "cube", "spot"];
    for case in conform::cases() {
        let n = &case.name;
        let matrix = shapes.iter().filter(|s| in_matrix(s)(n)).count();
        assert_eq!(
            matrix + !n.starts_with("matrix.") as usize,
            1,
            "{n}: in no test, or in two"
        );
    }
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
            let mut scene = conform::shape_scene(Shape::Sphere).unwrap();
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
    let mut torus = conform::shape_scene(Shape::Torus).unwrap();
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
