//! The error budget, checked against the exact surface: what the model chooses meets the
//! budget when rendered (within the 1.5x the issue allows for any one case).

#[path = "../../tests/common/mod.rs"]
mod common;

use ashade::bench::scene_for;
use ashade::budget;
use ashade::reference::exact_supersampled;
use ashade::reference::frame_error;
use ashade::shading::Preset;
use ashade::DrawOptions;
use common::{assert_clean, renderer};

/// What a budget chooses among on `r`: its sample counts, and the largest shaded per sample.
fn samplings(r: &ashade::Renderer) -> Vec<budget::Sampling> {
    budget::Sampling::options(&r.supported_sample_counts(), r.device().sample_rate_shading())
}

/// `scene` drawn on `r`, against its exact surfaces box-filtered 4×4 a pixel.
fn rendered_error(r: &mut ashade::Renderer, scene: &ashade::Scene) -> ashade::metrics::ErrorStats {
    let exact = exact_supersampled(scene, 4).unwrap();
    let centre = exact_supersampled(scene, 1).unwrap();
    let p = r.prepare(scene).unwrap();
    let frame = r.draw_with(&p, DrawOptions::default()).unwrap();
    frame_error(&frame, &exact, &centre).0
}

#[test]
fn the_chosen_configuration_meets_its_budget_on_the_canonical_sphere() {
    let mut r = renderer();
    let supported = samplings(&r);
    let mut report = Vec::new();
    for (preset, size) in [
        (Preset::Flat, (256, 256)),
        (Preset::Gouraud, (512, 512)),
        (Preset::BlinnPhong, (384, 216)),
        (Preset::Gooch, (512, 512)),
    ] {
        for max_error in [0.02, 0.008, 0.006] {
            let mut scene = scene_for(preset, 8, 1, size).unwrap();
            let mut choice = budget::choose(&scene, max_error, &supported);
            assert!(choice.reachable, "{preset} {max_error}: {choice}");
            budget::apply(&mut scene, &mut choice).unwrap();
            let all = rendered_error(&mut r, &scene);
            report.push(format!(
                "{preset} {}x{} budget {max_error}: {} samples, {:?} stacks, predicted {:.5}, measured {:.5}",
                size.0, size.1, choice.samples, choice.objects[0].tessellation, choice.predicted, all.rmse
            ));
            assert!(all.rmse <= 1.5 * max_error, "{}", report.last().unwrap());
        }
    }
    println!("{}", report.join("\n"));
    assert_clean(r);
}

#[test]
fn with_shadows_the_budget_meets_its_error_and_takes_a_cheaper_map_where_it_may() {
    // The bench's shadow scenes (the sphere over a plane under each light) in three modes and
    // a torus over the plane, two sizes, three budgets; measured against the exact surfaces with exact shadow rays,
    // box-filtered (4×4 a pixel). The issue asks 95 % within the budget; every case within
    // 1.5× of it, as the budget's other tests.
    use ashade::bench::shadows::CASES;
    use ashade::conform::shadows::{scene, ShadowCase};
    let mut r = renderer();
    let supported = samplings(&r);
    let budgets = [0.02, 0.01, 0.006];
    let (mut report, mut over, mut within, mut cases) = (Vec::new(), Vec::new(), 0, 0);
    // The torus, not fitted on, shadows itself where the model sees only its shadow on the
    // plane.
    let grid = (CASES
        .iter()
        .flat_map(|&c| [Preset::BlinnPhong, Preset::Gooch, Preset::Phong].map(|p| (c, p))))
    .chain([(ShadowCase::Torus, Preset::BlinnPhong)]);
    for (case, preset) in grid {
        {
            for size in [(256, 256), (512, 512)] {
                let mut maps = Vec::new();
                for max_error in budgets {
                    let mut s = scene(case, preset, ashade::scene::Shadows::default()).unwrap();
                    s.size = size;
                    s.set_silhouettes(None);
                    let mut choice = budget::choose(&s, max_error, &supported);
                    let shadows = choice.shadows.clone().expect("the budget chooses the maps");
                    budget::apply(&mut s, &mut choice).unwrap();
                    assert_eq!(
                        s.shadows.map(|m| (m.resolution, m.kernel)),
                        Some((shadows.resolution, shadows.kernel))
                    );
                    let all = rendered_error(&mut r, &s);
                    report.push(format!(
                        "{case:?} {preset} {}x{} budget {max_error}: {}² maps, kernel {}, {} samples, {:?} stacks, predicted {:.5}{}, measured {:.5}",
                        size.0, size.1, shadows.resolution, shadows.kernel, choice.samples,
                        choice.objects[0].tessellation, choice.predicted,
                        if choice.reachable { "" } else { " (out of reach)" }, all.rmse
                    ));
                    cases += 1;
                    within += usize::from(all.rmse <= max_error);
                    // A budget the model finds out of reach renders the best it can.
                    if choice.reachable && all.rmse > 1.5 * max_error {
                        over.push(report.last().unwrap().clone());
                    }
                    maps.push(shadows.resolution);
                }
                // A smaller budget never takes a coarser map, and the largest takes a
                // cheaper one than the scene's default.
                assert!(maps.windows(2).all(|m| m[0] <= m[1]), "{case:?} {preset}: {maps:?}");
                let default = ashade::scene::shadows::DEFAULT_RESOLUTION;
                assert!(maps[0] < default, "{case:?} {preset} {size:?}: {maps:?}");
            }
        }
    }
    println!("{}", report.join("\n"));
    assert!(over.is_empty(), "beyond 1.5× their budget:\n{}", over.join("\n"));
    assert!(
        within * 100 >= cases * 95,
        "{within} of {cases} within the budget:\n{}",
        report.join("\n")
    );
    assert_clean(r);
}

#[test]
fn a_budget_with_a_fixed_shadow_map_or_kernel_is_refused_by_name() {
    for (flag, value) in [("--shadow-map", "512"), ("--shadow-kernel", "3")] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashade"))
            .args(["render", "--max-error", "0.01", flag, value, "--explain"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flag}: {err}");
        assert!(err.contains(flag) && err.contains("--max-error"), "{err}");
    }
}

#[test]
fn a_scene_file_may_ask_for_a_budget_and_a_bad_one_names_its_line() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("budget-scene");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = |max_error: &str| {
        let path = dir.join("s.toml");
        std::fs::write(
            &path,
            format!(
                "[output]\nmax_error = {max_error}\n[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n[[object]]\nmesh = \"sphere\"\n"
            ),
        )
        .unwrap();
        ashade::Scene::load(&path)
    };
    assert_eq!(scene("0.006").unwrap().max_error, Some(0.006));
    let e = scene("-2").unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("max_error"), "{e}");
}

#[test]
fn a_budget_below_the_floor_renders_the_best_it_can_and_says_so() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("budget-floor");
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("x.png");
    let _ = std::fs::remove_file(&png);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashade"))
        .env("ASHADE_VALIDATION", "1")
        .args(["render", "--max-error", "0.0001", "--size", "128x128", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("below what this device reaches"), "{stderr}");
    assert_eq!(
        stderr.lines().filter(|l| l.contains("below what")).count(),
        1,
        "{stderr}"
    );
    assert!(png.exists());
}

#[test]
fn an_obj_mesh_gets_a_level_of_detail_that_meets_its_budget_against_the_full_mesh() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/models/spot/spot.obj");
    let mut r = renderer();
    let supported = samplings(&r);
    let mut report = Vec::new();
    for (preset, max_error) in [(Preset::Phong, 0.02), (Preset::Flat, 0.03), (Preset::Gouraud, 0.02)] {
        let mut scene = ashade::Scene::from_obj(&path).unwrap();
        scene.size = (256, 256);
        scene.set_preset(preset);
        scene.set_silhouettes(None);
        let full = scene.objects[0].mesh.triangle_count();
        let (boxed, centre) = ashade::calibrate::full_mesh_reference(&mut r, &scene).unwrap();
        let mut choice = budget::choose(&scene, max_error, &supported);
        assert!(choice.reachable, "{preset} {max_error}: {choice}");
        assert!(
            choice.objects[0].lod.is_some(),
            "{preset} {max_error}: a level of detail: {choice}"
        );
        budget::apply(&mut scene, &mut choice).unwrap();
        let kept = scene.objects[0].mesh.triangle_count();
        assert!(kept < full, "{preset}: {kept} of {full} triangles");
        assert_eq!(choice.objects[0].triangles, kept as f64, "apply reports the real count");
        let p = r.prepare(&scene).unwrap();
        let frame = r.draw_with(&p, DrawOptions::default()).unwrap();
        let (all, _) = frame_error(&frame, &boxed, &centre);
        report.push(format!(
            "{preset} budget {max_error}: {kept} of {full} triangles, {} samples, predicted {:.5}, measured {:.5}",
            choice.samples, choice.predicted, all.rmse
        ));
        assert!(all.rmse <= 1.5 * max_error, "{}", report.last().unwrap());
    }
    println!("{}", report.join("\n"));
    assert_clean(r);
}

/// The bunny as `ashade bench --budget` frames it: its bounding sphere the canonical unit
/// sphere, seen from `distance` by the canonical camera, at `size`.
fn bunny_on_camera(preset: Preset, size: (u32, u32), distance: f64) -> ashade::Scene {
    let path =
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/models/stanford-bunny.obj");
    let bunny = ashade::Scene::from_obj(&path).unwrap();
    let mut base = scene_for(preset, 8, 1, size).unwrap();
    base.camera.eye = glam::DVec3::Z * distance;
    ashade::budget::on_camera(&bunny, &base, preset)
}

/// The level-of-detail model alone, fitted on smooth meshes, under-predicts the scanned
/// bunny's levels: in `ashade bench --budget` it chose 1/512 of the extent in the first case
/// here and measured 0.0196 against its budget of 0.01 (the second: 1/256, 0.0201 against
/// 0.01). Measured on thumbnails first, the chosen level meets the budget itself.
#[test]
fn a_scanned_mesh_measured_on_thumbnails_meets_its_budget() {
    let mut r = renderer();
    let supported: Vec<budget::Sampling> = samplings(&r).into_iter().filter(|s| s.samples <= 4).collect();
    let mut report = Vec::new();
    for (preset, size, distance, max_error) in [
        (Preset::Phong, (256, 256), 2.5, 0.01),
        (Preset::BlinnPhong, (512, 512), 3.5, 0.01),
    ] {
        let mut scene = bunny_on_camera(preset, size, distance);
        let (boxed, centre) = ashade::calibrate::full_mesh_reference(&mut r, &scene).unwrap();
        let model_alone = budget::choose(&scene, max_error, &supported);
        let calibration = ashade::calibrate::calibrate(&mut r, &scene, &supported, &mut |_, _, _| {}).unwrap();
        assert!(!calibration.is_empty());
        let mut choice = budget::choose_with(&scene, max_error, &supported, &calibration);
        assert!(choice.reachable, "{preset} {max_error}: {choice}");
        let half = (size.0 / 2, size.1 / 2);
        assert_eq!(choice.objects[0].measured_on, Some(half), "{choice}");
        budget::apply_with(&mut scene, &mut choice, &calibration).unwrap();
        let p = r.prepare(&scene).unwrap();
        let frame = r.draw_with(&p, DrawOptions::default()).unwrap();
        let (all, _) = frame_error(&frame, &boxed, &centre);
        report.push(format!(
            "{preset} {}x{} at {distance}, budget {max_error}: {:?} of the extent ({:?} by the model alone), \
             {} triangles, {} samples, predicted {:.5}, measured {:.5}",
            size.0,
            size.1,
            choice.objects[0].lod,
            model_alone.objects[0].lod,
            scene.objects[0].mesh.triangle_count(),
            choice.samples,
            choice.predicted,
            all.rmse
        ));
        assert!(all.rmse <= max_error, "{}", report.last().unwrap());
    }
    println!("{}", report.join("\n"));
    assert_clean(r);
}

#[test]
fn render_measures_an_obj_meshs_levels_before_choosing_and_explain_says_so() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashade"))
        .env("ASHADE_VALIDATION", "1")
        .arg("render")
        .arg(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/models/spot/spot.obj"))
        .args([
            "--mode",
            "phong",
            "--size",
            "320x180",
            "--max-error",
            "0.01",
            "--explain",
        ])
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("measuring object 1's 8 levels of detail on a 160x90 thumbnail"),
        "{stderr}"
    );
    assert!(stdout.contains("levels measured on a 160x90 thumbnail"), "{stdout}");
}

#[test]
fn with_measured_levels_a_smaller_budget_never_chooses_fewer_samples_nor_a_coarser_level() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/models/spot/spot.obj");
    let mut r = renderer();
    let supported = samplings(&r);
    for preset in [Preset::Flat, Preset::Phong, Preset::Textured] {
        let mut scene = ashade::Scene::from_obj(&path).unwrap();
        scene.size = (320, 240);
        scene.set_preset(preset);
        scene.set_silhouettes(None);
        let calibration = ashade::calibrate::calibrate(&mut r, &scene, &supported, &mut |_, _, _| {}).unwrap();
        // Finer is larger: samples, then the level (the full mesh finest of all).
        let fineness = |c: &budget::Choice| {
            let lod = c.objects[0].lod.map_or(u32::MAX, |e| (1.0 / e) as u32);
            ((c.samples, c.per_sample), lod)
        };
        let mut last: Option<((u32, bool), u32)> = None;
        for i in 0..40 {
            let e = 0.05 * 0.9f64.powi(i);
            let c = budget::choose_with(&scene, e, &supported, &calibration);
            assert!(c.objects[0].measured_on.is_some(), "{c}");
            if c.reachable {
                assert!(c.predicted <= e * (1.0 + 1e-9), "{preset} {e}: {c}");
            }
            let now = fineness(&c);
            if let Some(before) = last {
                assert!(
                    now.0 >= before.0 && now.1 >= before.1,
                    "{preset}: budget {e} chose {now:?} after {before:?}"
                );
            }
            last = Some(now);
        }
    }
    assert_clean(r);
}

/// A thumbnail that fails (here a Vulkan call made to fail on purpose) leaves the choice to the
/// error model, says so, and the render still completes, validation-clean.
#[test]
#[cfg(feature = "fault-injection")]
fn a_failed_thumbnail_falls_back_to_the_model_and_says_so() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("budget-fault");
    std::fs::create_dir_all(&dir).unwrap();
    let mut fell_back = 0;
    for k in [30, 50, 80] {
        let png = dir.join(format!("x{k}.png"));
        let _ = std::fs::remove_file(&png);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashade"))
            .env("ASHADE_VALIDATION", "1")
            .env("ASHADE_FAULT", format!("vk-call:{k}"))
            .arg("render")
            .arg(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/models/spot/spot.obj"))
            .args(["--size", "160x160", "--max-error", "0.02", "-o"])
            .arg(&png)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        if stderr.contains("could not measure the levels of detail") {
            fell_back += 1;
            assert!(stderr.contains("choosing by the error model alone"), "{stderr}");
            assert!(out.status.success(), "call {k}: {stderr}");
            assert!(png.exists(), "call {k}: no PNG; {stderr}");
        } else {
            // The fault landed elsewhere: a clear error and no PNG, or nothing at all.
            assert!(out.status.success() || stderr.contains("error"), "call {k}: {stderr}");
        }
    }
    assert!(fell_back > 0, "no injected fault landed in the thumbnails");
}

/// MSAA shades a pixel once, so a minified texture aliases at any sample count: textured Spot
/// at 256² measured 0.0122 at 4 samples against its full mesh at 16 (0.0150 at 1), the budget
/// grid's cases that nothing reached. Shading each of the 4 samples takes it to 0.0076. A flat
/// colour has nothing to gain: it is shaded once either way, and gives the same bytes.
#[test]
fn shading_each_sample_smooths_a_minified_texture_that_msaa_leaves_aliased() {
    let mut r = renderer();
    assert!(
        r.device().sample_rate_shading(),
        "lavapipe shades per sample; this test needs a device that does"
    );
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/models/spot/spot.obj");
    let spot = ashade::Scene::from_obj(&path).unwrap();
    let mut base = scene_for(Preset::Textured, 8, 1, (256, 256)).unwrap();
    base.camera.eye = glam::DVec3::Z * 2.5;
    let mut scene = ashade::budget::on_camera(&spot, &base, Preset::Textured);
    let (boxed, centre) = ashade::calibrate::full_mesh_reference(&mut r, &scene).unwrap();
    scene.samples = 4;
    let mut render = |s: &ashade::Scene| {
        let p = r.prepare(s).unwrap();
        r.draw_with(&p, DrawOptions::default()).unwrap()
    };
    let msaa = frame_error(&render(&scene), &boxed, &centre).0.rmse;
    scene.sample_shading = true;
    let each = frame_error(&render(&scene), &boxed, &centre).0.rmse;
    assert!(
        each < 0.75 * msaa,
        "shaded per sample {each:.5}, once per pixel {msaa:.5}"
    );
    scene.set_preset(Preset::Flat);
    scene.objects[0].material.texture = None;
    let per_sample = render(&scene).rgba;
    scene.sample_shading = false;
    assert!(
        render(&scene).rgba == per_sample,
        "a flat colour changed when shaded per sample"
    );
    assert_clean(r);
}

/// The budget's reach — the sphere round a mesh's vertices, from its bounds' centre — on both
/// sides. The projected radius the model predicts from holds every drawn pixel of the object:
/// a fine sphere's outline lies within a pixel inside it, and a cube, whose corners reach √3
/// where its faces reach 1, stays inside it however it turns. With the eye just inside the
/// reach the object is taken to fill the view; just outside, the radius is still at least
/// the view (never NaN, never small).
#[test]
fn the_projected_radius_holds_the_drawn_object_on_both_sides_of_its_reach() {
    use std::sync::Arc;
    let mut r = renderer();
    // The farthest drawn pixel centre from the image centre (the object's centre is there).
    let farthest = |f: &ashade::Frame| {
        let (w, h) = (f.width, f.height);
        let mut far = 0.0f64;
        for y in 0..h {
            for x in 0..w {
                if f.pixel(x, y)[..3] != [0, 0, 0] {
                    let (dx, dy) = (x as f64 + 0.5 - w as f64 / 2.0, y as f64 + 0.5 - h as f64 / 2.0);
                    far = far.max(dx.hypot(dy));
                }
            }
        }
        far
    };
    let mut s = ashade::Scene::lecture_sphere(256).unwrap();
    s.size = (256, 256);
    let radius = budget::projected_radius(&s, &s.objects[0]);
    let drawn = farthest(&r.render(&s).unwrap());
    assert!(
        drawn <= radius && drawn >= radius - 1.5,
        "sphere: drawn out to {drawn:.2} px, projected radius {radius:.2}"
    );
    let mut cube = s.clone();
    cube.objects[0].mesh = Arc::new(ashade::mesh::cube());
    let mut widest = 0.0f64;
    let mut radius = 0.0;
    for (axis, degrees) in [
        (glam::DVec3::Y, 0.0f64),
        (glam::DVec3::Y, 45.0),
        (glam::DVec3::new(1.0, 1.0, 0.0), 54.7),
        (glam::DVec3::new(1.0, -2.0, 0.5), 70.0),
    ] {
        cube.objects[0].transform = glam::DMat4::from_axis_angle(axis.normalize(), degrees.to_radians())
            * glam::DMat4::from_scale(glam::DVec3::splat(0.5));
        radius = budget::projected_radius(&cube, &cube.objects[0]);
        let drawn = farthest(&r.render(&cube).unwrap());
        assert!(
            drawn <= radius,
            "cube turned {degrees}° about {axis}: drawn out to {drawn:.2} px, projected radius {radius:.2}"
        );
        widest = widest.max(drawn);
    }
    // A reach of the faces' 1 instead of the corners' √3 would be 0.5 of this.
    assert!(
        widest > 0.75 * radius,
        "the cube's corners reach {widest:.2} px of {radius:.2}"
    );

    let view = s.size.1 as f64;
    for (d, inside) in [(0.98, true), (1.02, false)] {
        s.camera.eye = glam::DVec3::new(0.0, 0.0, d);
        let radius = budget::projected_radius(&s, &s.objects[0]);
        if inside {
            assert_eq!(radius, view, "eye {d} from the centre: the sphere fills the view");
        } else {
            assert!(
                radius.is_finite() && radius >= view,
                "eye {d} from the centre: {radius}"
            );
        }
    }
    assert_clean(r);
}
