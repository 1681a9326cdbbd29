//! The error model: the image error a configuration will have, predicted from the object's
//! projected size, its tessellation and the sample count, fitted to `ashade bench` data.
//!
//! The error is the RMSE over the whole image against the box-filtered exact surface (the
//! bench's `rmse`). For a sphere of projected radius R pixels in a W×H image, with n stacks
//! (2n slices) and s samples per pixel, its square is modelled as the sum of four parts:
//!
//! ```text
//! RMSE² = F²                                  8-bit rounding, uniform ±½ step
//!       + (πR²/WH) · (A n^-q)²                shading inside the outline
//!       + (2πR/WH) · E_s (R/R0)^-β            aliasing along the outline, per outline pixel
//!       + (2πR/WH) · G · sag^k                the polygon's outline off the circle,
//!                                             sag = R (1 − cos(π / 2n)) pixels
//! ```
//!
//! A and q come from the shading error alone (one sample, the pixels both images cover), as
//! the bench's convergence orders do; E_s is the residual once the polygon is finer than a
//! tenth of a pixel, at the smaller of the bench's two projected sizes (R0), and β how it
//! falls with R between the two; G and k are a log-log fit of what remains against the sag.
//! Each mode is fitted on its own (its colours at the rim set E and G).

use serde::Serialize;

use super::{BenchRow, EIGHT_BIT_FLOOR};

/// The sphere as the bench frames it: radius 1 at distance 3 with a 45° field of view.
pub fn canonical_radius_px(height: u32) -> f64 {
    let angular = (1.0f64 / 3.0).asin();
    0.5 * height as f64 * angular.tan() / 22.5f64.to_radians().tan()
}

/// Where an object lands in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The object's projected radius, pixels.
    pub radius_px: f64,
}

impl View {
    /// The bench's sphere in a `width`×`height` image.
    pub fn canonical(width: u32, height: u32) -> View {
        View {
            width,
            height,
            radius_px: canonical_radius_px(height),
        }
    }

    pub(super) fn fractions(self) -> (f64, f64) {
        let area = self.width as f64 * self.height as f64;
        let r = self.radius_px;
        (
            std::f64::consts::PI * r * r / area,
            2.0 * std::f64::consts::PI * r / area,
        )
    }
}

/// The fitted constants of one mode (see the module docs).
#[derive(Clone, Debug, Serialize)]
pub struct ModeModel {
    /// Mode (preset name).
    pub mode: String,
    /// Shading error at one stack, A.
    pub a: f64,
    /// Shading error's order, q.
    pub order: f64,
    /// Outline aliasing per outline pixel at radius `r0`, per sample count: (s, E_s).
    pub edge: Vec<(u32, f64)>,
    /// The radius the edge terms were measured at, R0.
    pub r0: f64,
    /// How the edge term falls with the radius, β.
    pub edge_power: f64,
    /// The polygon-outline term's gain, G.
    pub sag_gain: f64,
    /// Its power, k.
    pub sag_power: f64,
}

/// One mode model per mode.
#[derive(Clone, Debug, Serialize)]
pub struct ErrorModel {
    /// Per mode.
    pub modes: Vec<ModeModel>,
}

pub(super) fn line_fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let sxx: f64 = points.iter().map(|p| p.0 * p.0).sum();
    let sxy: f64 = points.iter().map(|p| p.0 * p.1).sum();
    let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    slope.is_finite().then(|| ((sy - slope * sx) / n, slope))
}

pub(super) fn median(mut v: Vec<f64>) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

fn sag(radius_px: f64, stacks: u32) -> f64 {
    radius_px * (1.0 - (std::f64::consts::PI / (2.0 * stacks as f64)).cos())
}

impl ModeModel {
    /// The predicted RMSE of `stacks` stacks at `samples` per pixel in `view`.
    pub fn predict(&self, stacks: u32, samples: u32, view: View) -> f64 {
        self.predict_surface(stacks as f64, sag(view.radius_px, stacks), samples, view, 1.0)
    }

    /// The predicted RMSE of a surface that shades as a sphere of `stacks` stacks (any
    /// positive value; infinite for the reference surface itself) and whose outline lies up
    /// to `deviation_px` pixels off the reference's, with `outline_scale` times the outline
    /// of the sphere of its projected radius: the form [`ModeModel::predict`] gives the
    /// sphere, applied to a level of detail of a mesh (see `crate::budget`).
    pub fn predict_surface(&self, stacks: f64, deviation_px: f64, samples: u32, view: View, outline_scale: f64) -> f64 {
        let (inside, outline) = view.fractions();
        let outline = outline * outline_scale;
        let shading = self.a * stacks.powf(-self.order);
        let edge = self.edge_term(samples, view);
        let polygon = self.sag_gain * deviation_px.max(0.0).powf(self.sag_power);
        let mse = EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR + inside * shading * shading + outline * (edge + polygon);
        mse.max(0.0).sqrt()
    }
}

impl ModeModel {
    /// The outline's aliasing per outline pixel at `samples` in `view`, E_s (R/R0)^-β; a
    /// sample count between two measured ones takes the nearer-below's E_s.
    pub fn edge_term(&self, samples: u32, view: View) -> f64 {
        let edge = self
            .edge
            .iter()
            .filter(|(s, _)| *s <= samples.max(1))
            .max_by_key(|(s, _)| *s)
            .or(self.edge.first())
            .map_or(0.0, |e| e.1);
        edge * (view.radius_px / self.r0).powf(-self.edge_power)
    }
}

impl ErrorModel {
    /// Fits every mode in `rows` (the canonical sphere of `ashade bench`, so the projected
    /// radius is known from each row's height).
    pub fn fit(rows: &[BenchRow]) -> ErrorModel {
        let mut modes: Vec<String> = Vec::new();
        for r in rows.iter().filter(|r| r.stacks > 0) {
            if !modes.contains(&r.mode) {
                modes.push(r.mode.clone());
            }
        }
        let floor2 = EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR;
        let fitted = modes.into_iter().filter_map(|mode| {
            let mine: Vec<&BenchRow> = rows.iter().filter(|r| r.mode == mode && r.stacks > 0).collect();
            // Shading: corrected for the floor, points well above it.
            let shading: Vec<(f64, f64)> = mine
                .iter()
                .filter(|r| r.samples == 1)
                .filter_map(|r| {
                    let e = r.shading_rmse?;
                    (e > 2.0 * EIGHT_BIT_FLOOR).then(|| ((r.stacks as f64).ln(), (e * e - floor2).sqrt().ln()))
                })
                .collect();
            let (ln_a, slope) = line_fit(&shading)?;
            let (a, order) = (ln_a.exp(), -slope);
            // What the outline carries, per outline pixel, for each row.
            let residual = |r: &BenchRow| {
                let view = View::canonical(r.width, r.height);
                let (inside, outline) = view.fractions();
                let s = a * (r.stacks as f64).powf(-order);
                let e = (r.rmse * r.rmse - floor2 - inside * s * s) / outline;
                (view.radius_px, e)
            };
            let mut radii: Vec<f64> = mine.iter().map(|r| canonical_radius_px(r.height)).collect();
            radii.sort_by(f64::total_cmp);
            radii.dedup();
            let (r0, r1) = (*radii.first()?, *radii.last()?);
            let mut samples: Vec<u32> = mine.iter().map(|r| r.samples).collect();
            samples.sort();
            samples.dedup();
            let fine = |r: &&&BenchRow| sag(canonical_radius_px(r.height), r.stacks) < 0.1;
            let edge_at = |s: u32, radius: f64| {
                median(
                    mine.iter()
                        .filter(|r| r.samples == s && (canonical_radius_px(r.height) - radius).abs() < 0.5)
                        .filter(fine)
                        .map(|r| residual(r).1)
                        .collect(),
                )
                .map(|e| e.max(0.0))
            };
            let edge: Vec<(u32, f64)> = samples.iter().filter_map(|&s| Some((s, edge_at(s, r0)?))).collect();
            // β from the one-sample edge term at the two radii (the multisampled ones are too
            // close to zero at the larger radius to say).
            let edge_power = match (edge_at(1, r0), edge_at(1, r1)) {
                (Some(e0), Some(e1)) if e0 > 0.0 && e1 > 0.0 && r1 > r0 => (e0 / e1).ln() / (r1 / r0).ln(),
                _ => 0.0,
            };
            let model_edge = |s: u32, radius: f64| {
                edge.iter().find(|e| e.0 == s).map_or(0.0, |e| e.1) * (radius / r0).powf(-edge_power)
            };
            let polygon: Vec<(f64, f64)> = mine
                .iter()
                .filter_map(|r| {
                    let (radius, e) = residual(r);
                    let d = e - model_edge(r.samples, radius);
                    let sg = sag(radius, r.stacks);
                    (sg > 0.2 && d > 0.0).then(|| (sg.ln(), d.ln()))
                })
                .collect();
            let (ln_g, sag_power) = line_fit(&polygon)?;
            Some(ModeModel {
                mode,
                a,
                order,
                edge,
                r0,
                edge_power,
                sag_gain: ln_g.exp(),
                sag_power,
            })
        });
        ErrorModel {
            modes: fitted.collect(),
        }
    }

    /// The model of `mode`, if it was fitted.
    pub fn mode(&self, mode: &str) -> Option<&ModeModel> {
        self.modes.iter().find(|m| m.mode == mode)
    }

    /// Predicted over measured RMSE for every row `fit` could model.
    pub fn ratios(&self, rows: &[BenchRow]) -> Vec<f64> {
        rows.iter()
            .filter(|r| r.stacks > 0)
            .filter_map(|r| {
                let m = self.mode(&r.mode)?;
                Some(m.predict(r.stacks, r.samples, View::canonical(r.width, r.height)) / r.rmse)
            })
            .collect()
    }
}

/// The model's form, its constants and how well it reproduces `rows`, as Markdown.
pub fn error_model_markdown(model: &ErrorModel, rows: &[BenchRow], source: &str) -> String {
    let mut md = String::from(
        "# The error model\n\n\
         Predicted RMSE over the image against the box-filtered exact surface, for a sphere of \
         projected radius R px in a W×H image at n stacks (2n slices) and s samples per pixel \
         (`src/bench/model.rs` explains each term):\n\n\
         ```text\n\
         RMSE² = F² + (πR²/WH)·(A n^-q)² + (2πR/WH)·(E_s (R/R0)^-β + G·sag^k),\n\
         sag = R (1 − cos(π/2n)),   F = 1/(255·√12)\n\
         ```\n\n",
    );
    md += "A level of detail of an OBJ mesh (meshoptimizer's simplifier, its surface within ε of \
           the mesh's largest extent D of the full one) is predicted against the full mesh by the \
           same form: its outline term at sag = ε·D·R/ρ pixels (ρ: the distance from the centre \
           of the mesh's bounds to its farthest vertex, the radius R is the projection of), and \
           its shading term at the stacks n of the sphere whose chord sag is the same fraction \
           of its radius, 1 − cos(π/2n) = ε·D/ρ. The full mesh has only the outline's aliasing.\n\n";
    md += &format!("Fitted to {source} (`ashade bench --fit`).\n\n");
    md += "| mode | A | q | R0 px | E_1 | E_4 | β | G | k |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for m in &model.modes {
        let e = |s: u32| {
            m.edge
                .iter()
                .find(|e| e.0 == s)
                .map_or("–".to_string(), |e| format!("{:.5}", e.1))
        };
        md += &format!(
            "| {} | {:.4} | {:.3} | {:.1} | {} | {} | {:.3} | {:.4} | {:.3} |\n",
            m.mode,
            m.a,
            m.order,
            m.r0,
            e(1),
            e(4),
            m.edge_power,
            m.sag_gain,
            m.sag_power
        );
    }
    let ratios = model.ratios(rows);
    let within = |lo: f64, hi: f64| ratios.iter().filter(|&&x| x > lo && x < hi).count();
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    md += &format!(
        "\nAgainst the rows it was fitted on ({} configurations): predicted/measured median {:.3}, \
         {} within 1.25× either way, {} within 1.5×, range {lo:.2}–{hi:.2}. This is the fit's own \
         data: a check of its form, not of its predictions elsewhere.\n",
        ratios.len(),
        median(ratios.clone()).unwrap_or(f64::NAN),
        within(0.8, 1.25),
        within(1.0 / 1.5, 1.5),
    );
    // Out of sample: fitted on each output size alone, predicting the other (β is then 0).
    let mut sizes: Vec<(u32, u32)> = rows.iter().map(|r| (r.width, r.height)).collect();
    sizes.sort();
    sizes.dedup();
    for &(w, h) in &sizes {
        let (train, test): (Vec<BenchRow>, Vec<BenchRow>) =
            rows.iter().cloned().partition(|r| (r.width, r.height) == (w, h));
        if test.iter().all(|r| r.stacks == 0) {
            continue;
        }
        let ratios = ErrorModel::fit(&train).ratios(&test);
        let inside = ratios.iter().filter(|&&x| x > 1.0 / 1.5 && x < 1.5).count();
        md += &format!(
            "\nFitted on {w}x{h} alone and predicting the other size: median {:.3}, {inside} of {} within 1.5×.\n",
            median(ratios.clone()).unwrap_or(f64::NAN),
            ratios.len()
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn committed() -> Vec<BenchRow> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/bench/bench.csv");
        let mut r = csv::Reader::from_path(path).unwrap();
        r.deserialize().collect::<std::result::Result<_, _>>().unwrap()
    }

    #[test]
    fn the_model_reproduces_the_committed_bench_within_its_stated_spread() {
        let rows = committed();
        let model = ErrorModel::fit(&rows);
        assert_eq!(model.modes.len(), 6, "every mode is fitted");
        let ratios = model.ratios(&rows);
        let within = ratios.iter().filter(|&&x| x > 0.8 && x < 1.25).count() as f64 / ratios.len() as f64;
        assert!(within >= 0.9, "only {within:.2} within 1.25x");
        assert!(ratios.iter().all(|&x| x > 1.0 / 1.5 && x < 1.5), "{ratios:?}");
        // The orders are the bench's convergence orders.
        let q = |m: &str| model.mode(m).unwrap().order;
        assert!((q("flat") - 1.0).abs() < 0.1 && (q("phong") - 2.08).abs() < 0.1);
    }

    #[test]
    fn more_stacks_or_samples_never_predict_more_error() {
        let model = ErrorModel::fit(&committed());
        for m in &model.modes {
            for view in [
                View::canonical(512, 512),
                View::canonical(1920, 1080),
                View::canonical(256, 256),
            ] {
                let mut last = f64::INFINITY;
                for n in [4, 8, 16, 32, 64, 128, 256] {
                    let e = m.predict(n, 1, view);
                    assert!(e <= last + 1e-12, "{}: {n} stacks predicts {e} > {last}", m.mode);
                    assert!(m.predict(n, 4, view) <= e + 1e-12, "{}: 4 samples worse at {n}", m.mode);
                    last = e;
                }
                assert!(last >= EIGHT_BIT_FLOOR, "below the 8-bit floor");
            }
        }
    }
}
