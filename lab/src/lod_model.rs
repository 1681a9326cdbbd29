//! The level-of-detail model: how a mode's simplified levels of an OBJ mesh err against the
//! full mesh, fitted to `ashade-lab lod-fit` data, with the sphere model's outline terms.

use ashade::budget::{ErrorModel, LodModel, View};
use ashade::metrics::EIGHT_BIT_FLOOR;
use ashade::stats::{line_fit, median};

use crate::lod_fit::LodRow;

/// Fits every mode of `rows` (lod.csv), with `sphere`'s outline terms: γ the median, over the
/// full-mesh rows, of what the outline carries against the sphere's prediction for that length
/// (hidden and low-contrast silhouette edges make it below 1, a texture's own aliasing above);
/// c and p a log-log fit of each level's MSE above the full mesh's in the same view, c raised
/// to the 75th percentile of the fit's residuals.
pub fn lod_models(rows: &[LodRow], sphere: &ErrorModel) -> Vec<LodModel> {
    let floor2 = EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR;
    let mut modes: Vec<&str> = Vec::new();
    for r in rows {
        if !modes.contains(&r.mode.as_str()) {
            modes.push(&r.mode);
        }
    }
    let view = |r: &LodRow| View {
        width: r.width,
        height: r.height,
        radius_px: r.radius_px,
    };
    modes
        .into_iter()
        .filter_map(|mode| {
            let m = sphere.mode(mode)?;
            let mine: Vec<&LodRow> = rows.iter().filter(|r| r.mode == mode).collect();
            let full = |r: &LodRow| {
                mine.iter()
                    .find(|f| {
                        f.lod == 0.0
                            && (f.mesh.as_str(), f.width, f.height, f.samples)
                                == (r.mesh.as_str(), r.width, r.height, r.samples)
                            && f.distance == r.distance
                    })
                    .map(|f| f.rmse)
            };
            let gains: Vec<f64> = mine
                .iter()
                .filter(|r| r.lod == 0.0)
                .map(|r| {
                    let (_, outline) = view(r).fractions();
                    (r.rmse * r.rmse - floor2).max(0.0)
                        / (outline * r.outline_scale * m.edge_term(r.samples)).max(1e-30)
                })
                .collect();
            let outline_gain = median(gains)?;
            let points: Vec<(f64, f64)> = mine
                .iter()
                .filter(|r| r.lod > 0.0)
                .filter_map(|r| {
                    let above = r.rmse * r.rmse - full(r)?.powi(2);
                    let (inside, _) = view(r).fractions();
                    (above > 0.0 && r.relative > 0.0).then(|| (r.relative.ln(), (above / inside).ln()))
                })
                .collect();
            let (ln_c, power) = line_fit(&points)?;
            let mut residuals: Vec<f64> = points.iter().map(|&(x, y)| y - (ln_c + power * x)).collect();
            residuals.sort_by(f64::total_cmp);
            let lift = residuals.get(residuals.len() * 3 / 4).copied().unwrap_or(0.0).max(0.0);
            Some(LodModel {
                mode: mode.to_string(),
                outline_gain,
                gain: (ln_c + lift).exp(),
                power,
                points: points.len(),
            })
        })
        .collect()
}

/// How `lods` predicts `rows`: (rows, median predicted/measured RMSE, how many predicted at or
/// above what they measured, how many within 1.5× either way).
fn lod_ratios<'a>(
    lods: &[LodModel],
    sphere: &ErrorModel,
    rows: impl Iterator<Item = &'a LodRow>,
) -> (usize, f64, usize, usize) {
    let floor2 = EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR;
    let ratios: Vec<f64> = rows
        .filter_map(|r| {
            let l = lods.iter().find(|l| l.mode == r.mode)?;
            let m = sphere.mode(&r.mode)?;
            let view = View {
                width: r.width,
                height: r.height,
                radius_px: r.radius_px,
            };
            let predicted = (floor2 + l.share(m, r.relative, r.samples, view, r.outline_scale)).sqrt();
            Some(predicted / r.rmse)
        })
        .collect();
    let within = ratios.iter().filter(|&&x| x > 1.0 / 1.5 && x < 1.5).count();
    let above = ratios.iter().filter(|&&x| x >= 1.0).count();
    (ratios.len(), median(ratios).unwrap_or(f64::NAN), above, within)
}

/// The level-of-detail model's section of error-model.md: its form, constants and how it
/// reproduces the calibration rows it was fitted to.
pub fn lod_model_markdown(
    lods: &[LodModel],
    sphere: &ErrorModel,
    rows: &[LodRow],
    source: &str,
    held_out: Option<(&[LodRow], &str)>,
) -> String {
    let mut md = format!(
        "\n## Levels of detail of OBJ meshes\n\n\
         Predicted RMSE against the full mesh (at 16 samples a pixel) of a level of detail whose \
         surface lies within ε of the mesh's largest extent D of the full one:\n\n\
         ```text\n\
         RMSE² = F² + k·[(L/WH)·γ·E_s + (πR²/WH)·c·x^p],   x = ε·D/ρ\n\
         ```\n\n\
         L: the projected length of the mesh's silhouette edges ((e·n0)(e·n1) ≤ 0, hidden ones \
         included); E_s: the sphere's term above; ρ: the distance from the centre of the \
         bounds to the farthest vertex; k: the material's contrast against the background, \
         Σ(c_r − bg)² against the lecture material's on black. Fitted to {source} (`ashade-lab lod-fit`: the teapot and fandisk, every mode, 2 sizes, 2 distances, every level and 1 \
         and 4 samples; meshes other than the two `ashade-lab budget` checks it on). γ is the \
         median of the full mesh's outline error against the sphere's; c and p a log-log fit of \
         each level's MSE above the full mesh's, c raised to the fit's 75th percentile.\n\n\
         | mode | γ | c | p | levels fitted |\n|---|---:|---:|---:|---:|\n"
    );
    for l in lods {
        md += &format!(
            "| {} | {:.3} | {:.3} | {:.3} | {} |\n",
            l.mode, l.outline_gain, l.gain, l.power, l.points
        );
    }
    let (n, med, above, within) = lod_ratios(lods, sphere, rows.iter());
    md += &format!(
        "\nAgainst the {n} rows it was fitted on: predicted/measured median {med:.3}, {above} predicted at \
         or above what they measured, {within} within 1.5× either way.\n"
    );
    if let Some((held, held_source)) = held_out {
        let mut meshes: Vec<&str> = Vec::new();
        for r in held {
            if !meshes.contains(&r.mesh.as_str()) {
                meshes.push(&r.mesh);
            }
        }
        md += &format!(
            "\nAgainst meshes it was not fitted on ({held_source}, `ashade-lab lod-fit --meshes`), \
             the levels of detail alone (the full meshes' rows left out), predicted/measured RMSE:\n\n\
             | mesh | levels | median | predicted at or above | within 1.5× | median, 1/64–1/256 | \
             median, 1/512–1/2048 | median, 1/4096–1/8192 |\n\
             |---|---:|---:|---:|---:|---:|---:|---:|\n"
        );
        for mesh in meshes {
            let mine = |lo: f64, hi: f64| held.iter().filter(move |r| r.mesh == mesh && r.lod > lo && r.lod <= hi);
            let (n, med, above, within) = lod_ratios(lods, sphere, mine(0.0, 1.0));
            let band = |lo: f64, hi: f64| lod_ratios(lods, sphere, mine(lo, hi)).1;
            md += &format!(
                "| {mesh} | {n} | {med:.3} | {above} | {within} | {:.3} | {:.3} | {:.3} |\n",
                band(1.0 / 300.0, 1.0),
                band(1.0 / 3000.0, 1.0 / 300.0),
                band(0.0, 1.0 / 3000.0)
            );
        }
    }
    md += &format!(
        "\n### Measured on thumbnails before choosing\n\n\
         The model carries over poorly to meshes it was not fitted on (the table above). Where \
         it counts most, it is worse: the chooser takes the coarsest level predicted within a \
         budget, which is where a prediction too low lands, and in `ashade-lab budget` the \
         bunny's chosen levels measured 1.45–2 times their predicted RMSE (median), 57 of its 135 \
         cases within budget. Neither the simplifier's distance nor a level's normal deviation \
         tells the bunny apart from the teapot, and a level's error does not add to the full \
         mesh's aliasing as the model has it: at 1/256 of the extent in Phong at distance 6 the \
         bunny measures 0.0108 at 256² and 0.0082 at 960×540, while its full mesh falls from \
         0.0076 to 0.0032. So `render --max-error` and `bench --budget` first draw \
         each OBJ object alone at every level, its full mesh and every sample count, against the \
         full mesh at 16 samples a pixel, on two thumbnails of the asked view (same camera and \
         aspect, half and a quarter of its height; images at most {} pixels high at their own \
         size). Each configuration's MSE is carried on from the larger thumbnail to the asked \
         height at the rate the two show per doubling of the height: within 1/2 and 1 for the \
         full mesh (its aliasing falls along the outline), within 1 and 2 for a level (its departure from the full \
         mesh never falls: details a thumbnail blurs away show at a larger size); a coarser level \
         is never taken to err less than a finer one. Without a device to draw them \
         (`budget::choose`), the model alone predicts.\n",
        ashade::budget::MEASURED_UP_TO
    );
    md
}
