//! The error budget, checked against the exact surface: what the model chooses meets the
//! budget when rendered (within the 1.5x the issue allows for any one case).

mod common;

use ashade::bench::{frame_error, scene_for};
use ashade::budget;
use ashade::reference::exact_supersampled;
use ashade::shading::Preset;
use ashade::DrawOptions;
use common::{assert_clean, renderer};

#[test]
fn the_chosen_configuration_meets_its_budget_on_the_canonical_sphere() {
    let mut r = renderer();
    let supported = r.supported_sample_counts();
    let mut report = Vec::new();
    for (preset, size) in [
        (Preset::Flat, (256, 256)),
        (Preset::Gouraud, (512, 512)),
        (Preset::BlinnPhong, (384, 216)),
        (Preset::Gooch, (512, 512)),
    ] {
        for max_error in [0.02, 0.008, 0.006] {
            let mut scene = scene_for(preset, 8, 1, size).unwrap();
            let choice = budget::choose(&scene, max_error, &supported);
            assert!(choice.reachable, "{preset} {max_error}: {choice}");
            budget::apply(&mut scene, &choice).unwrap();
            let exact = exact_supersampled(&scene, 4).unwrap();
            let centre = exact_supersampled(&scene, 1).unwrap();
            let p = r.prepare(&scene).unwrap();
            let frame = r.draw_with(&p, DrawOptions::default()).unwrap();
            let (all, _) = frame_error(&frame, &exact, &centre);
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
