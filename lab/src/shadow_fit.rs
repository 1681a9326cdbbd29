//! The budget's shadow term, fitted to the bench's shadow rows (`ashade bench --shadows`,
//! docs/bench/shadows.csv; `ashade::budget::ShadowKernel` gives the form). Per PCF kernel, G
//! and p are a log-log fit of each row's shadow MSE (its MSE less the scene's without
//! shadows) over its edges' weight, against the texel's width in pixels; G is then lifted so
//! that [`crate::fit::LIFT_QUANTILE`] of the rows are predicted at or above what they
//! measured. The cost is a least-squares fit of each row's time over the same light's
//! no-shadow row.

use ashade::bench::shadows::ShadowRow;
use ashade::budget::{ShadowCost, ShadowKernel, SHADOW_KERNELS};
use ashade::stats::{line_fit, quantile};

use crate::fit::LIFT_QUANTILE;

/// The rows a kernel's fit uses: shadowed, with an edge the model found and an error above
/// the rest of the scene's.
fn fitted_rows(rows: &[ShadowRow], kernel: u32) -> impl Iterator<Item = &ShadowRow> {
    (rows.iter()).filter(move |r| r.kernel == kernel && r.resolution > 0 && r.edge_weight > 0.0 && r.shadow_mse() > 0.0)
}

/// The texel's width in pixels at row `r`'s map.
fn texel_px(r: &ShadowRow) -> f64 {
    r.texel_px_res / r.resolution as f64
}

/// The shadow-edge model of every kernel of [`SHADOW_KERNELS`] the rows measured.
pub fn shadow_model(rows: &[ShadowRow]) -> Vec<ShadowKernel> {
    SHADOW_KERNELS
        .iter()
        .filter_map(|&kernel| {
            let points: Vec<(f64, f64)> = fitted_rows(rows, kernel)
                .map(|r| (texel_px(r).ln(), (r.shadow_mse() / r.edge_weight).ln()))
                .collect();
            let (a, power) = line_fit(&points)?;
            // An edge cannot err less for a wider texel.
            let power = power.max(0.0);
            let mut k = ShadowKernel {
                kernel,
                gain: a.exp(),
                power,
                points: points.len(),
            };
            let needs: Vec<f64> = fitted_rows(rows, kernel)
                .map(|r| r.shadow_mse() / predicted(&k, r))
                .collect();
            k.gain *= quantile(needs, LIFT_QUANTILE)?.max(1.0);
            Some(k)
        })
        .collect()
}

/// Row `r`'s shadow MSE as `k` predicts it.
pub fn predicted(k: &ShadowKernel, r: &ShadowRow) -> f64 {
    r.edge_weight * k.gain * texel_px(r).powf(k.power)
}

/// The added time of shadow maps, fitted over every shadowed row against its light's
/// no-shadow row.
pub fn shadow_cost(rows: &[ShadowRow]) -> ShadowCost {
    let (mut ata, mut atb) = (glam::DMat3::ZERO, glam::DVec3::ZERO);
    for r in rows.iter().filter(|r| r.resolution > 0) {
        let Some(base) = rows.iter().find(|b| b.case == r.case && b.resolution == 0) else {
            continue;
        };
        let texels = r.resolution as f64 * r.resolution as f64 / 1e6;
        let pixels = r.width as f64 * r.height as f64 / 1e6;
        let x = glam::DVec3::new(
            r.views as f64,
            r.views as f64 * texels,
            pixels * (r.kernel * r.kernel) as f64,
        );
        let added = r.median_ms - base.median_ms;
        ata += glam::DMat3::from_cols(x * x.x, x * x.y, x * x.z);
        atb += x * added;
    }
    let solved = (ata.determinant().abs() > 1e-12).then(|| ata.inverse() * atb);
    let c = solved.unwrap_or(glam::DVec3::new(1.0, 10.0, 15.0));
    ShadowCost {
        per_view: c.x.max(0.0),
        per_mtexel: c.y.max(1e-3),
        per_mpixel_tap: c.z.max(1e-3),
    }
}

/// The fit's report: its constants, and each row's predicted against measured shadow MSE.
pub fn shadow_markdown(model: &[ShadowKernel], cost: &ShadowCost, rows: &[ShadowRow], source: &str) -> String {
    let mut md = format!(
        "\n## The shadow term\n\n\
         Fitted to {source} (`ashade bench --shadows`): per PCF kernel K, a shadow map's MSE is \
         predicted as Σ w·G·(τ/N)^p over the shadow edges the budget finds \
         (`ashade::budget::shadow_edges`: w is an edge's length on screen times the squared \
         colour its shadow takes away, over W·H; τ/N the map texel's width there in pixels). \
         G is lifted so that {:.0}% of the rows are predicted at or above what they measured.\n\n\
         | kernel | G | p | rows |\n|---:|---:|---:|---:|\n",
        100.0 * LIFT_QUANTILE
    );
    for k in model {
        md += &format!(
            "| {0}×{0} | {1:.4} | {2:.3} | {3} |\n",
            k.kernel, k.gain, k.power, k.points
        );
    }
    md += &format!(
        "\nAdded time (ms, the bench's device): views × ({:.3} + {:.3} × N²/10⁶) + {:.3} × W·H/10⁶ × K².\n\n\
         | light | map | PCF | texel px | measured shadow MSE | predicted | predicted / measured |\n\
         |---|---:|---:|---:|---:|---:|---:|\n",
        cost.per_view, cost.per_mtexel, cost.per_mpixel_tap
    );
    for r in rows.iter().filter(|r| r.resolution > 0) {
        let Some(k) = model.iter().find(|k| k.kernel == r.kernel) else {
            continue;
        };
        let p = predicted(k, r);
        md += &format!(
            "| {} | {}² | {2}×{2} | {3:.2} | {4:.2e} | {5:.2e} | {6:.2} |\n",
            r.case,
            r.resolution,
            r.kernel,
            texel_px(r),
            r.shadow_mse(),
            p,
            p / r.shadow_mse().max(1e-30)
        );
    }
    md
}
