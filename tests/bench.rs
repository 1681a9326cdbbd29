//! The bench's error figures are the comparator's: recomputed here from a fresh render, the
//! exact images and `metrics::error_stats`, they agree, so the README's table cannot drift from
//! what the conformance suite measures. Nothing here is timed.

mod common;

use ashade::bench::{self, BenchConfig};
use ashade::metrics::{error_stats, to_linear};
use ashade::reference::exact_supersampled;
use ashade::shading::Preset;
use ashade::DrawOptions;

#[test]
fn bench_error_figures_match_the_comparator() {
    let cfg = BenchConfig {
        presets: vec![Preset::Flat, Preset::Phong],
        tessellations: vec![4, 8],
        samples: vec![1, 4],
        sizes: vec![(96, 64)],
        frames: 1,
        warmup: 0,
        supersample: 3,
    };
    let mut r = common::renderer();
    let rows = bench::run(&mut r, &cfg, &mut |_, _, _| {}, &mut |_| {}).unwrap();
    let measured: Vec<_> = rows.iter().filter(|r| r.mode != "clear-only").collect();
    assert_eq!(measured.len(), 2 * 2 * 2, "every configuration measured");
    for row in measured {
        let preset: Preset = row.mode.parse().unwrap();
        let scene = bench::scene_for(preset, row.stacks, row.samples, (row.width, row.height)).unwrap();
        let prepared = r.prepare(&scene).unwrap();
        let frame = r
            .draw_with(
                &prepared,
                DrawOptions {
                    coverage: row.samples == 1,
                    ..Default::default()
                },
            )
            .unwrap();
        let actual = to_linear(&frame.to_rgb8());
        let boxed = exact_supersampled(&scene, cfg.supersample).unwrap();
        let all = error_stats(frame.width, frame.height, &actual, &boxed.color, None);
        let what = format!("{} {} stacks {}x", row.mode, row.stacks, row.samples);
        assert!(
            (all.rmse - row.rmse).abs() < 1e-12,
            "{what}: RMSE {} vs {}",
            all.rmse,
            row.rmse
        );
        assert!((all.max - row.max_error).abs() < 1e-12, "{what}: max");
        assert!((all.flip_mean - row.flip_mean).abs() < 1e-9, "{what}: FLIP");
        if row.samples == 1 {
            let centre = exact_supersampled(&scene, 1).unwrap();
            let covered = frame.covered.clone().unwrap();
            let s = error_stats(
                frame.width,
                frame.height,
                &actual,
                &centre.color,
                Some((&covered, &centre.covered)),
            );
            assert_eq!(row.shading_rmse, Some(s.rmse), "{what}: shading RMSE");
            assert_eq!(
                (row.only_render, row.only_exact),
                (Some(s.only_actual), Some(s.only_expected))
            );
        } else {
            assert_eq!(row.shading_rmse, None);
        }
        assert_eq!(row.triangles, 4 * row.stacks as usize * (row.stacks as usize - 1));
    }
    // More tessellation, less error; per-pixel Phong converges faster than flat.
    let orders = bench::convergence(&rows);
    let order = |m: &str| orders.iter().find(|o| o.mode == m).map(|o| o.order).unwrap_or(f64::NAN);
    assert!(order("phong") > order("flat"), "{orders:?}");
    common::assert_clean(r);
}

#[test]
fn the_committed_views_are_what_bench_views_measures() {
    // The error model is fitted to docs/bench/views.csv; one of its views, measured again
    // here, gives the same figures (to what another driver's rounding may move them).
    let committed: Vec<bench::ViewRow> =
        csv::Reader::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/bench/views.csv"))
            .unwrap()
            .deserialize()
            .collect::<Result<_, _>>()
            .unwrap();
    let (size, distance) = (bench::VIEW_SIZES[0], bench::VIEW_DISTANCES[2]);
    let mut r = common::renderer();
    let rows = bench::solid_views_at(&mut r, &["sphere"], &[size], &[distance], &mut |_, _, _| {}).unwrap();
    assert_eq!(
        rows.len(),
        6 * ashade::budget::TESSELLATIONS.len() * 2,
        "every mode, tessellation and sample count"
    );
    for row in &rows {
        let same = committed
            .iter()
            .find(|c| {
                (
                    c.solid.as_str(),
                    c.mode.as_str(),
                    c.stacks,
                    c.samples,
                    c.width,
                    c.height,
                    c.distance,
                ) == (
                    "sphere",
                    row.mode.as_str(),
                    row.stacks,
                    row.samples,
                    size.0,
                    size.1,
                    distance,
                )
            })
            .unwrap_or_else(|| panic!("{} {}×{} not committed", row.mode, row.stacks, row.samples));
        let what = format!("{} {} stacks {}x", row.mode, row.stacks, row.samples);
        assert!((row.radius_px - same.radius_px).abs() < 1e-9, "{what}: radius");
        assert!(
            (row.rmse - same.rmse).abs() <= 0.02 * same.rmse + 1e-4,
            "{what}: {} vs {}",
            row.rmse,
            same.rmse
        );
        assert_eq!(
            row.shading_rmse.is_some(),
            row.samples == 1,
            "{what}: shading error with one sample"
        );
    }
    common::assert_clean(r);
}
