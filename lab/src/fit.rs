//! `ashade-lab fit`: the budget's models fitted to the bench runs committed in docs/bench/
//! (`ashade::budget::model` gives the form of each), their report (error-model.md) and the
//! Rust file the product compiles them in from (`src/budget/fitted.rs`).
//!
//! A and q come from the shading error alone (one sample, the pixels both images cover), as
//! the bench's convergence orders do. The other terms are fitted over many views: the bench's
//! two and those of `ashade-lab views` (3 sizes × 3 distances, every tessellation the budget
//! chooses from). E_s is the median residual once the polygon is finer than a tenth of a
//! pixel: over those views it does not fall or grow with R, but scatters by ±30 % with where
//! the outline lands on the pixel grid. G and k are a log-log fit of what remains against the
//! sag. λ ≥ 1 lifts the shading and polygon terms to the 90th percentile of what the fitted
//! views needed where those terms carry most of the error.
//!
//! The torus is predicted with the sphere's constants: a torus fitted on its own views with
//! this form predicted the budget's torus cases worse (the form's πR² and 2πR do not describe
//! a ring).

use ashade::bench::BenchRow;
use ashade::budget::{sag, ErrorModel, ModeModel, View};
use ashade::metrics::EIGHT_BIT_FLOOR;
use ashade::stats::{line_fit, median, quantile};

use crate::views::{ViewRow, VIEW_DISTANCES, VIEW_SIZES};

/// The share of the fitted views whose need the lift λ covers (see the module docs).
pub const LIFT_QUANTILE: f64 = 0.9;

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

/// Fits `mode`: the shading terms to `shading` (its one-sample rows), the rest to `rows`.
fn fit_mode(mode: &str, shading: &[Point], rows: &[Point]) -> Option<ModeModel> {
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

/// Fits every mode to `bench` (the canonical sphere of `ashade bench`, so the projected
/// radius is known from each row's height; the shading terms from these rows alone) and
/// the sphere rows of `views`.
pub fn error_model(bench: &[BenchRow], views: &[ViewRow]) -> ErrorModel {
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
        fit_mode(mode, shading, &rows)
    });
    ErrorModel {
        modes: fitted.collect(),
    }
}

/// Predicted over measured RMSE for every bench row `model` could predict.
pub fn ratios(model: &ErrorModel, rows: &[BenchRow]) -> Vec<f64> {
    rows.iter()
        .filter(|r| r.stacks > 0)
        .filter_map(|r| {
            let m = model.mode(&r.mode)?;
            Some(m.predict(r.stacks, r.samples, View::canonical(r.width, r.height)) / r.rmse)
        })
        .collect()
}

/// Predicted over measured RMSE for every row of `views` whose mode was fitted (the torus
/// with the sphere's constants).
pub fn view_ratios<'a>(model: &ErrorModel, views: impl IntoIterator<Item = &'a ViewRow>) -> Vec<f64> {
    views
        .into_iter()
        .filter_map(|r| {
            let m = model.mode(&r.mode)?;
            let p = Point::view(r);
            Some(m.predict(p.stacks, p.samples, p.view) / r.rmse)
        })
        .collect()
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
         (`src/budget/model.rs` explains each term):\n\n\
         ```text\n\
         RMSE² = F² + λ·(πR²/WH)·(A n^-q)² + (2πR/WH)·(E_s + λ·G·sag^k),\n\
         sag = R (1 − cos(π/2n)),   F = 1/(255·√12)\n\
         ```\n\n\
         A and q are fitted to the shading error of {} (`ashade bench`, one view of the sphere); \
         the other terms to it and to {} (`ashade-lab views`: the sphere and the torus in \
         every mode at {}, camera distances {}, every tessellation the budget chooses from, 1 and \
         4 samples; none of them a size or distance `ashade-lab budget` checks). E_s, the \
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
    line("the bench's sphere", "yes", &ratios(model, bench));
    for (solid, fitted) in [("sphere", "yes"), ("torus", "no (the sphere's constants)")] {
        let mine: Vec<&ViewRow> = views.iter().filter(|r| r.solid == solid).collect();
        if !mine.is_empty() {
            line(&format!("the views, {solid}"), fitted, &view_ratios(model, mine));
        }
    }
    // Out of sample: each distance of the sphere's views left out of the fit and predicted.
    for &d in &VIEW_DISTANCES {
        let (test, train) = at_distance(views, d);
        if test.is_empty() || train.is_empty() {
            continue;
        }
        let ratios = view_ratios(&error_model(bench, &train), &test);
        line(&format!("the sphere's views at distance {d}"), "no", &ratios);
    }
    md += "\nThe check that counts is `ashade-lab budget` (docs/bench/budget.md): other sizes \
           and distances again, and the configurations the chooser picks.\n";
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn committed<T: serde::de::DeserializeOwned>(name: &str) -> Vec<T> {
        let path = format!("{}/../docs/bench/{name}", env!("CARGO_MANIFEST_DIR"));
        let mut r = csv::Reader::from_path(path).unwrap();
        r.deserialize().collect::<std::result::Result<_, _>>().unwrap()
    }

    fn fitted() -> (ErrorModel, Vec<BenchRow>, Vec<ViewRow>) {
        let (bench, views) = (committed("bench.csv"), committed("views.csv"));
        (error_model(&bench, &views), bench, views)
    }

    /// A table made from known constants: every view of `VIEW_SIZES` × `VIEW_DISTANCES` ×
    /// the budget's tessellations × 1 and 4 samples, each RMSE exactly what `truth` predicts
    /// (no lift), the shading RMSE exactly floor² + (A n^-q)².
    fn synthetic(truth: &ModeModel) -> Vec<ViewRow> {
        let mut rows = Vec::new();
        for &(width, height) in &VIEW_SIZES {
            for &distance in &VIEW_DISTANCES {
                let radius_px = 0.3 * height as f64 * VIEW_DISTANCES[0] / distance;
                let view = View {
                    width,
                    height,
                    radius_px,
                };
                for n in ashade::budget::TESSELLATIONS {
                    for samples in [1, 4] {
                        let shading = truth.a * (n as f64).powf(-truth.order);
                        rows.push(ViewRow {
                            solid: "sphere".into(),
                            mode: truth.mode.clone(),
                            stacks: n,
                            samples,
                            width,
                            height,
                            distance,
                            radius_px,
                            rmse: truth.predict(n, samples, view),
                            shading_rmse: (samples == 1)
                                .then(|| (EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR + shading * shading).sqrt()),
                        });
                    }
                }
            }
        }
        rows
    }

    #[test]
    fn the_fit_recovers_the_constants_of_a_table_made_from_them() {
        let truth = ModeModel {
            mode: "phong".into(),
            a: 0.9,
            order: 2.0,
            edge: vec![(1, 0.02), (4, 0.006)],
            sag_gain: 0.05,
            sag_power: 1.4,
            lift: 1.0,
            points: 0,
        };
        let views = synthetic(&truth);
        let model = error_model(&[], &views);
        let m = model.mode("phong").expect("fitted");
        let near = |what: &str, got: f64, want: f64, rel: f64| {
            assert!(
                (got - want).abs() <= rel * want.abs(),
                "{what}: fitted {got}, made with {want}"
            );
        };
        // The shading terms are a straight line in log-log: exact to rounding.
        near("A", m.a, truth.a, 1e-9);
        near("q", m.order, truth.order, 1e-9);
        // E_s is the median over views finer than 0.1 px, which still carry a polygon term
        // G·sag^k below 0.05 · 0.1^1.4 = 2e-3: within that of the truth, and never below it.
        for (&(s, got), &(_, want)) in m.edge.iter().zip(&truth.edge) {
            assert!(
                got >= want && got - want < 2e-3,
                "E_{s}: fitted {got}, made with {want}"
            );
        }
        near("G", m.sag_gain, truth.sag_gain, 0.1);
        near("k", m.sag_power, truth.sag_power, 0.05);
        near("lift", m.lift, 1.0, 0.05);
        assert_eq!(m.points, views.len());
    }

    #[test]
    fn the_model_fitted_over_the_views_predicts_the_bench_at_or_above_within_its_spread() {
        let (model, bench, _) = fitted();
        assert_eq!(model.modes.len(), 6, "every mode is fitted");
        let ratios = ratios(&model, &bench);
        let (n, med, above, within, lo, hi) = spread(&ratios);
        let predictable = bench.iter().filter(|r| r.stacks > 0).count();
        assert_eq!(n, predictable, "a bench row the model cannot predict");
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
            let model = error_model(&bench, &train);
            let coarse: Vec<&ViewRow> = test
                .iter()
                .filter(|r| r.samples == 1 && (8..=24).contains(&r.stacks))
                .collect();
            let count = |m: &ErrorModel| {
                view_ratios(m, coarse.iter().copied())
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
        assert!(total > 0, "no coarse one-sample rows in the views");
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
                for n in ashade::budget::TESSELLATIONS {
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
