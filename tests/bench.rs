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
