//! The error model: the image error a configuration will have, predicted from the object's
//! projected size, its tessellation and the sample count, fitted to `ashade bench` data.
//!
//! The error is the RMSE over the whole image against the box-filtered exact surface (the
//! bench's `rmse`). For a sphere of projected radius R pixels in a W×H image, with n stacks
//! (2n slices) and s samples per pixel, its square is modelled as the sum of four parts:
//!
//! ```text
//! RMSE² = F²                                  8-bit rounding, uniform ±½ step
//!       + λ (πR²/WH) · (A n^-q)²              shading inside the outline
//!       + (2πR/WH) · E_s                      aliasing along the outline, per outline pixel
//!       + λ (2πR/WH) · G · sag^k              the polygon's outline off the circle,
//!                                             sag = R (1 − cos(π / 2n)) pixels
//! ```
//!
//! A and q come from the shading error alone (one sample, the pixels both images cover), as
//! the bench's convergence orders do. The other terms are fitted over many views: the bench's
//! two and those of `ashade bench --views` (3 sizes × 3 distances, every tessellation the
//! budget chooses from). E_s is the median residual once the polygon is finer than a tenth of a
//! pixel: over those views it does not fall or grow with R, but scatters by ±30 % with where
//! the outline lands on the pixel grid. G and k are a log-log fit of what remains against the
//! sag. λ ≥ 1 lifts the shading and polygon terms to the 90th percentile of what the fitted
//! views needed where those terms carry most of the error, so that a coarse tessellation is
//! predicted at or above what nine views in ten measure: the budget takes the coarsest level
//! predicted within it, which is where a prediction too low lands.
//!
//! Each mode is fitted on its own (its colours at the rim set E and G). The torus is predicted
//! with the sphere's constants, R its bounding sphere's projection: `--views` measures it too,
//! and a torus fitted on its own views with this form predicted the budget's torus cases worse
//! than the sphere's constants do (the form's πR² and 2πR do not describe a ring).

use serde::Serialize;

use super::views::{ViewRow, VIEW_DISTANCES, VIEW_SIZES};
use super::{BenchRow, EIGHT_BIT_FLOOR};

/// The share of the fitted views whose need the lift λ covers (see the module docs).
pub const LIFT_QUANTILE: f64 = 0.9;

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
    /// Outline aliasing per outline pixel, per sample count: (s, E_s).
    pub edge: Vec<(u32, f64)>,
    /// The polygon-outline term's gain, G.
    pub sag_gain: f64,
    /// Its power, k.
    pub sag_power: f64,
    /// The lift of the shading and polygon terms, λ.
    pub lift: f64,
    /// The configurations fitted.
    pub points: usize,
}

/// One mode model per mode.
#[derive(Clone, Debug, Serialize)]
pub struct ErrorModel {
    /// Per mode (the torus and OBJ meshes borrow them).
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

pub(super) fn median(v: Vec<f64>) -> Option<f64> {
    quantile(v, 0.5)
}

/// The `q`-quantile of `v` (nearest rank).
fn quantile(mut v: Vec<f64>, q: f64) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() as f64 * q) as usize).min(v.len().checked_sub(1)?);
    v.get(i).copied()
}

fn sag(radius_px: f64, stacks: u32) -> f64 {
    radius_px * (1.0 - (std::f64::consts::PI / (2.0 * stacks as f64)).cos())
}

/// One measured configuration of a procedural solid, as the fit sees it.
#[derive(Clone, Copy, Debug)]
struct Point {
    stacks: u32,
    samples: u32,
    view: View,
    rmse: f64,
    shading: Option<f64>,
}

impl Point {
    fn bench(r: &BenchRow) -> Point {
        Point {
            stacks: r.stacks,
            samples: r.samples,
            view: View::canonical(r.width, r.height),
            rmse: r.rmse,
            shading: r.shading_rmse,
        }
    }

    fn view(r: &ViewRow) -> Point {
        Point {
            stacks: r.stacks,
            samples: r.samples,
            view: View {
                width: r.width,
                height: r.height,
                radius_px: r.radius_px,
            },
            rmse: r.rmse,
            shading: r.shading_rmse,
        }
    }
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
        let (aliasing, body) = self.terms(stacks, deviation_px, samples, view, outline_scale);
        (EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR + aliasing + self.lift * body)
            .max(0.0)
            .sqrt()
    }

    /// The MSE of the outline's aliasing, and that of the shading and the polygon before the
    /// lift.
    fn terms(&self, stacks: f64, deviation_px: f64, samples: u32, view: View, outline_scale: f64) -> (f64, f64) {
        let (inside, outline) = view.fractions();
        let outline = outline * outline_scale;
        let shading = self.a * stacks.powf(-self.order);
        let polygon = self.sag_gain * deviation_px.max(0.0).powf(self.sag_power);
        (
            outline * self.edge_term(samples),
            inside * shading * shading + outline * polygon,
        )
    }

    /// The outline's aliasing per outline pixel at `samples`, E_s; a sample count between two
    /// measured ones takes the nearer-below's.
    pub fn edge_term(&self, samples: u32) -> f64 {
        self.edge
            .iter()
            .filter(|(s, _)| *s <= samples.max(1))
            .max_by_key(|(s, _)| *s)
            .or(self.edge.first())
            .map_or(0.0, |e| e.1)
    }

    /// Fits `mode`: the shading terms to `shading` (its one-sample rows), the rest to `rows`.
    fn fit(mode: &str, shading: &[Point], rows: &[Point]) -> Option<ModeModel> {
        let floor2 = EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR;
        let points: Vec<(f64, f64)> = shading
            .iter()
            .filter(|p| p.samples == 1)
            .filter_map(|p| {
                let e = p.shading?;
                (e > 2.0 * EIGHT_BIT_FLOOR).then(|| ((p.stacks as f64).ln(), (e * e - floor2).sqrt().ln()))
            })
            .collect();
        let (ln_a, slope) = line_fit(&points)?;
        let (a, order) = (ln_a.exp(), -slope);
        // What the outline carries, per outline pixel.
        let residual = |p: &Point| {
            let (inside, outline) = p.view.fractions();
            let s = a * (p.stacks as f64).powf(-order);
            (p.rmse * p.rmse - floor2 - inside * s * s) / outline
        };
        let fine = |p: &&Point| sag(p.view.radius_px, p.stacks) < 0.1;
        let mut samples: Vec<u32> = rows.iter().map(|p| p.samples).collect();
        samples.sort();
        samples.dedup();
        let edge: Vec<(u32, f64)> = samples
            .iter()
            .filter_map(|&s| {
                let at: Vec<f64> = rows
                    .iter()
                    .filter(|p| p.samples == s)
                    .filter(fine)
                    .map(residual)
                    .collect();
                Some((s, median(at)?.max(0.0)))
            })
            .collect();
        let edge_of = |s: u32| edge.iter().find(|e| e.0 == s).map_or(0.0, |e| e.1);
        let polygon: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|p| {
                let d = residual(p) - edge_of(p.samples);
                let sg = sag(p.view.radius_px, p.stacks);
                (sg > 0.2 && d > 0.0).then(|| (sg.ln(), d.ln()))
            })
            .collect();
        let (ln_g, sag_power) = line_fit(&polygon)?;
        let mut model = ModeModel {
            mode: mode.to_string(),
            a,
            order,
            edge,
            sag_gain: ln_g.exp(),
            sag_power,
            lift: 1.0,
            points: rows.len(),
        };
        // The lift each row needs where the shading and the polygon carry at least half of the
        // modelled error above the floor.
        let needs: Vec<f64> = rows
            .iter()
            .filter_map(|p| {
                let n = p.stacks as f64;
                let (aliasing, body) = model.terms(n, sag(p.view.radius_px, p.stacks), p.samples, p.view, 1.0);
                (body > 0.0 && body >= aliasing).then(|| (p.rmse * p.rmse - floor2 - aliasing) / body)
            })
            .collect();
        model.lift = quantile(needs, LIFT_QUANTILE).unwrap_or(1.0).max(1.0);
        Some(model)
    }
}

impl ErrorModel {
    /// Fits every mode to `bench` (the canonical sphere of `ashade bench`, so the projected
    /// radius is known from each row's height; the shading terms from these rows alone) and
    /// the sphere rows of `views`.
    pub fn fit(bench: &[BenchRow], views: &[ViewRow]) -> ErrorModel {
        let mut modes: Vec<&str> = Vec::new();
        for m in bench
            .iter()
            .filter(|r| r.stacks > 0)
            .map(|r| r.mode.as_str())
            .chain(views.iter().map(|r| r.mode.as_str()))
        {
            if !modes.contains(&m) {
                modes.push(m);
            }
        }
        let fitted = modes.iter().filter_map(|&mode| {
            let canonical: Vec<Point> = bench
                .iter()
                .filter(|r| r.mode == mode && r.stacks > 0)
                .map(Point::bench)
                .collect();
            let mut rows = canonical.clone();
            rows.extend(
                views
                    .iter()
                    .filter(|r| r.solid == "sphere" && r.mode == mode)
                    .map(Point::view),
            );
            let shading = if canonical.is_empty() { &rows } else { &canonical };
            ModeModel::fit(mode, shading, &rows)
        });
        ErrorModel {
            modes: fitted.collect(),
        }
    }

    /// The model of `mode`, if it was fitted.
    pub fn mode(&self, mode: &str) -> Option<&ModeModel> {
        self.modes.iter().find(|m| m.mode == mode)
    }

    /// Predicted over measured RMSE for every bench row `fit` could model.
    pub fn ratios(&self, rows: &[BenchRow]) -> Vec<f64> {
        rows.iter()
            .filter(|r| r.stacks > 0)
            .filter_map(|r| {
                let m = self.mode(&r.mode)?;
                Some(m.predict(r.stacks, r.samples, View::canonical(r.width, r.height)) / r.rmse)
            })
            .collect()
    }

    /// Predicted over measured RMSE for every row of `views` whose mode was fitted (the torus
    /// with the sphere's constants).
    pub fn view_ratios<'a>(&self, views: impl IntoIterator<Item = &'a ViewRow>) -> Vec<f64> {
        views
            .into_iter()
            .filter_map(|r| {
                let m = self.mode(&r.mode)?;
                let p = Point::view(r);
                Some(m.predict(p.stacks, p.samples, p.view) / r.rmse)
            })
            .collect()
    }
}

/// (rows, median predicted/measured, how many at or above 1, how many within 1.5× either way,
/// lowest, highest) of `ratios`.
fn spread(ratios: &[f64]) -> (usize, f64, usize, usize, f64, f64) {
    let within = ratios.iter().filter(|&&x| x > 1.0 / 1.5 && x < 1.5).count();
    let above = ratios.iter().filter(|&&x| x >= 1.0).count();
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    let med = median(ratios.to_vec()).unwrap_or(f64::NAN);
    (ratios.len(), med, above, within, lo, hi)
}

fn constants_table(models: &[ModeModel]) -> String {
    let mut md = String::from(
        "| mode | A | q | E_1 | E_4 | G | k | λ | rows |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for m in models {
        let e = |s: u32| {
            m.edge
                .iter()
                .find(|e| e.0 == s)
                .map_or("–".to_string(), |e| format!("{:.5}", e.1))
        };
        md += &format!(
            "| {} | {:.4} | {:.3} | {} | {} | {:.4} | {:.3} | {:.3} | {} |\n",
            m.mode,
            m.a,
            m.order,
            e(1),
            e(4),
            m.sag_gain,
            m.sag_power,
            m.lift,
            m.points
        );
    }
    md
}

/// The sphere's rows of `views` at `distance`, and the others: a held-out set and what to fit
/// without it.
fn at_distance(views: &[ViewRow], distance: f64) -> (Vec<ViewRow>, Vec<ViewRow>) {
    views
        .iter()
        .filter(|r| r.solid == "sphere")
        .cloned()
        .partition(|r| r.distance == distance)
}

/// The model's form, its constants and how well it reproduces `bench` and `views`, as
/// Markdown; `sources` names the two files.
pub fn error_model_markdown(
    model: &ErrorModel,
    bench: &[BenchRow],
    views: &[ViewRow],
    sources: (&str, &str),
) -> String {
    let mut md = format!(
        "# The error model\n\n\
         Predicted RMSE over the image against the box-filtered exact surface, for a sphere of \
         projected radius R px in a W×H image at n stacks (2n slices) and s samples per pixel \
         (`src/bench/model.rs` explains each term):\n\n\
         ```text\n\
         RMSE² = F² + λ·(πR²/WH)·(A n^-q)² + (2πR/WH)·(E_s + λ·G·sag^k),\n\
         sag = R (1 − cos(π/2n)),   F = 1/(255·√12)\n\
         ```\n\n\
         A and q are fitted to the shading error of {} (`ashade bench`, one view of the sphere); \
         the other terms to it and to {} (`ashade bench --views`: the sphere and the torus in \
         every mode at {}, camera distances {}, every tessellation the budget chooses from, 1 and \
         4 samples; none of them a size or distance `ashade bench --budget` checks). E_s, the \
         aliasing per outline pixel, is the median over the views once the polygon is finer than \
         a tenth of a pixel: it does not follow R, but scatters by ±30 % with where the outline \
         lands on the pixel grid. λ ≥ 1 lifts the shading and polygon terms to the {:.0}th \
         percentile of what the views needed where those terms carry most of the error, so that \
         a coarse tessellation is predicted at or above what most views measure. The torus is \
         predicted with the sphere's constants (R: its bounding sphere's projection); fitted on \
         its own views with this form, it predicted the budget's torus cases worse.\n\n",
        sources.0,
        sources.1,
        VIEW_SIZES.map(|(w, h)| format!("{w}x{h}")).join(", "),
        VIEW_DISTANCES.map(|d| d.to_string()).join(", "),
        LIFT_QUANTILE * 100.0
    );
    md += "A level of detail of an OBJ mesh (meshoptimizer's simplifier, its surface within ε of \
           the mesh's largest extent D of the full one) is predicted against the full mesh by the \
           same form: its outline term at sag = ε·D·R/ρ pixels (ρ: the distance from the centre \
           of the mesh's bounds to its farthest vertex, the radius R is the projection of), and \
           its shading term at the stacks n of the sphere whose chord sag is the same fraction \
           of its radius, 1 − cos(π/2n) = ε·D/ρ. The full mesh has only the outline's aliasing.\n\n";
    md += &constants_table(&model.modes);
    md += "\nPredicted / measured RMSE:\n\n\
           | rows | fitted on them | rows | median | predicted at or above | within 1.5× | range |\n\
           |---|---|---:|---:|---:|---:|---|\n";
    let mut line = |what: &str, fitted: &str, ratios: &[f64]| {
        let (n, med, above, within, lo, hi) = spread(ratios);
        md += &format!("| {what} | {fitted} | {n} | {med:.3} | {above} | {within} | {lo:.2}–{hi:.2} |\n");
    };
    line("the bench's sphere", "yes", &model.ratios(bench));
    for (solid, fitted) in [("sphere", "yes"), ("torus", "no (the sphere's constants)")] {
        let mine: Vec<&ViewRow> = views.iter().filter(|r| r.solid == solid).collect();
        if !mine.is_empty() {
            line(&format!("the views, {solid}"), fitted, &model.view_ratios(mine));
        }
    }
    // Out of sample: each distance of the sphere's views left out of the fit and predicted.
    for &d in &VIEW_DISTANCES {
        let (test, train) = at_distance(views, d);
        if test.is_empty() || train.is_empty() {
            continue;
        }
        let ratios = ErrorModel::fit(bench, &train).view_ratios(&test);
        line(&format!("the sphere's views at distance {d}"), "no", &ratios);
    }
    md += "\nThe check that counts is `ashade bench --budget` (docs/bench/budget.md): other sizes \
           and distances again, and the configurations the chooser picks.\n";
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn committed<T: serde::de::DeserializeOwned>(name: &str) -> Vec<T> {
        let path = format!("{}/docs/bench/{name}", env!("CARGO_MANIFEST_DIR"));
        let mut r = csv::Reader::from_path(path).unwrap();
        r.deserialize().collect::<std::result::Result<_, _>>().unwrap()
    }

    fn fitted() -> (ErrorModel, Vec<BenchRow>, Vec<ViewRow>) {
        let (bench, views) = (committed("bench.csv"), committed("views.csv"));
        (ErrorModel::fit(&bench, &views), bench, views)
    }

    #[test]
    fn the_model_fitted_over_the_views_predicts_the_bench_at_or_above_within_its_spread() {
        let (model, bench, _) = fitted();
        assert_eq!(model.modes.len(), 6, "every mode is fitted");
        let ratios = model.ratios(&bench);
        let (n, med, above, within, lo, hi) = spread(&ratios);
        assert_eq!(n, 168);
        assert!((1.0..1.3).contains(&med), "median predicted/measured {med}");
        assert!(above as f64 >= 0.8 * n as f64, "only {above} of {n} at or above");
        assert!(within as f64 >= 0.95 * n as f64 && lo > 0.8 && hi < 1.75, "{lo}–{hi}");
        // The orders are the bench's convergence orders.
        let q = |m: &str| model.mode(m).unwrap().order;
        assert!((q("flat") - 1.0).abs() < 0.1 && (q("phong") - 2.08).abs() < 0.1);
    }

    #[test]
    fn a_distance_left_out_of_the_fit_is_predicted_at_or_above_where_the_polygon_dominates() {
        // The lift is meant for coarse tessellations seen from places the fit has not seen:
        // each distance of the views is left out in turn and its coarse one-sample rows
        // predicted (measured: 50, 68 and 66 of 72 at or above; without the lift 18, 36, 41).
        let (_, bench, views) = fitted();
        let (mut above, mut unlifted, mut total) = (0, 0, 0);
        for &d in &VIEW_DISTANCES {
            let (test, train) = at_distance(&views, d);
            let model = ErrorModel::fit(&bench, &train);
            let coarse: Vec<&ViewRow> = test
                .iter()
                .filter(|r| r.samples == 1 && (8..=24).contains(&r.stacks))
                .collect();
            let count = |m: &ErrorModel| {
                m.view_ratios(coarse.iter().copied())
                    .iter()
                    .filter(|&&x| x >= 1.0)
                    .count()
            };
            let mut plain = model.clone();
            plain.modes.iter_mut().for_each(|m| m.lift = 1.0);
            let (a, u) = (count(&model), count(&plain));
            assert!(
                3 * a >= 2 * coarse.len(),
                "distance {d}: {a} of {} at or above",
                coarse.len()
            );
            assert!(
                u < a,
                "distance {d}: the lift changed nothing ({u} of {})",
                coarse.len()
            );
            (above, unlifted, total) = (above + a, unlifted + u, total + coarse.len());
        }
        assert_eq!(total, 3 * 72);
        assert!(above * 5 >= total * 4, "{above} of {total} at or above");
        assert!(unlifted * 3 < above * 2, "without the lift {unlifted} of {total}");
    }

    #[test]
    fn more_stacks_or_samples_never_predict_more_error() {
        let (model, _, _) = fitted();
        for m in &model.modes {
            assert!(m.lift >= 1.0, "{}: lift {}", m.mode, m.lift);
            for view in [
                View::canonical(512, 512),
                View::canonical(1920, 1080),
                View::canonical(256, 256),
                View {
                    width: 192,
                    height: 192,
                    radius_px: 20.0,
                },
            ] {
                let mut last = f64::INFINITY;
                for n in crate::budget::TESSELLATIONS {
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
