//! `ashade-lab views`: the procedural solids seen from more places than the bench's one,
//! what the error model's outline and polygon terms are fitted to (docs/bench/views.csv).
//!
//! The bench draws the sphere at one distance, so its two output sizes show the model two
//! projected radii. How much an outline aliases per pixel, and how far a coarse polygon's
//! outline falls off the circle, depend on where the outline lands on the pixel grid and on
//! which vertices the silhouette passes through: from one view to the next they vary by
//! ±30 %, and a model fitted on one view misjudges the others (the budget's coarse spheres
//! measured up to 1.2× their prediction). So the sphere and the torus are drawn here in every
//! mode at 3 sizes × 3 camera distances, none of them a size or distance `ashade-lab
//! --budget` checks the model on, at every tessellation the budget chooses from and each
//! sample count up to 4, and measured against the exact surface.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::budget::{case_scene, solid_base, views};
use ashade::budget::TESSELLATIONS;
use ashade::reference::exact_supersampled;
use ashade::reference::frame_error;
use ashade::{DrawOptions, Renderer, Result};

/// The output sizes of `--views`.
pub const VIEW_SIZES: [(u32, u32); 3] = [(192, 192), (384, 384), (768, 432)];

/// The camera distances of `--views` (the sphere's radius is 1).
pub const VIEW_DISTANCES: [f64; 3] = [2.75, 4.5, 8.0];

/// One measured configuration: the columns of views.csv.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ViewRow {
    /// `sphere` or `torus`.
    pub solid: String,
    /// Mode.
    pub mode: String,
    /// Stacks (torus segments).
    pub stacks: u32,
    /// Samples per pixel.
    pub samples: u32,
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// Camera distance from the solid's centre.
    pub distance: f64,
    /// The projected radius of its bounding sphere, pixels (as the budget computes it).
    pub radius_px: f64,
    /// RMSE over the image against the box-filtered exact surface.
    pub rmse: f64,
    /// With one sample: RMSE over the pixels both cover against the exact value at each
    /// pixel centre (the shading error alone).
    pub shading_rmse: Option<f64>,
}

/// Measures every view (see the module docs); `progress(done, total, what)` before each.
pub fn solid_views(r: &mut Renderer, progress: &mut dyn FnMut(usize, usize, &str)) -> Result<Vec<ViewRow>> {
    solid_views_at(r, &["sphere", "torus"], &VIEW_SIZES, &VIEW_DISTANCES, progress)
}

/// [`solid_views`] for these solids (`sphere`, `torus`), sizes and distances only.
pub fn solid_views_at(
    r: &mut Renderer,
    solids: &[&'static str],
    sizes: &[(u32, u32)],
    distances: &[f64],
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<ViewRow>> {
    let samples: Vec<u32> = r.supported_sample_counts().into_iter().filter(|&s| s <= 4).collect();
    let missing = || ashade::Error::Internal("no exact image for a procedural solid".into());
    let total = solids.len() * views(sizes, distances).count();
    let mut built = HashMap::new();
    let mut rows = Vec::new();
    let mut done = 0;
    for &solid in solids {
        for (preset, size, distance) in views(sizes, distances) {
            progress(
                done,
                total,
                &format!("views: {solid} {preset} {}x{} at {distance}", size.0, size.1),
            );
            done += 1;
            let base = solid_base(preset, size, distance, solid)?;
            let probe = case_scene(&base, solid, 8, 1, &mut built)?;
            let boxed = exact_supersampled(&probe, 4).ok_or_else(missing)?;
            let centre = exact_supersampled(&probe, 1).ok_or_else(missing)?;
            let radius_px = ashade::budget::projected_radius(&probe, &probe.objects[0]);
            for &n in &TESSELLATIONS {
                for &s in &samples {
                    let scene = case_scene(&base, solid, n, s, &mut built)?;
                    let prepared = r.prepare(&scene)?;
                    let options = DrawOptions {
                        coverage: s == 1,
                        ..DrawOptions::default()
                    };
                    let frame = r.draw_with(&prepared, options)?;
                    let (all, shading) = frame_error(&frame, &boxed, &centre);
                    rows.push(ViewRow {
                        solid: solid.into(),
                        mode: preset.name(),
                        stacks: n,
                        samples: s,
                        width: size.0,
                        height: size.1,
                        distance,
                        radius_px,
                        rmse: all.rmse,
                        shading_rmse: shading.map(|e| e.rmse),
                    });
                }
            }
        }
    }
    progress(total, total, "done");
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_views_are_what_views_measures() {
        // The error model is fitted to docs/bench/views.csv; one of its views, measured again
        // here, gives the same figures (to what another driver's rounding may move them).
        let committed: Vec<ViewRow> = crate::read_rows(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../docs/bench/views.csv"
        )))
        .unwrap();
        let (size, distance) = (VIEW_SIZES[0], VIEW_DISTANCES[2]);
        let mut r = crate::test_renderer();
        let rows = solid_views_at(&mut r, &["sphere"], &[size], &[distance], &mut |_, _, _| {}).unwrap();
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
        let log = r.validation_log();
        drop(r);
        assert_eq!((log.errors(), log.warnings()), (0, 0), "{:?}", log.messages());
    }
}
