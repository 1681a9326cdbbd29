//! `ashade bench --shadows`: what a shadow map's resolution and filter cost and how far its
//! image lies from the exact shadows, on the sphere over a plane (`conform::shadows`) under a
//! distant, a spot and a point light: every configuration a budget may choose
//! ([`crate::budget::SHADOW_MAPS`], [`crate::budget::SHADOW_KERNELS`]), and the scene without
//! shadows, timed interleaved in one renderer per light, each last frame against the
//! reference rasteriser's exact shadow rays. Each row carries the shadow edges the budget
//! predicts from ([`crate::budget::shadow_edges`]), which `ashade-lab fit` fits its model to.

use serde::Serialize;

use super::time_interleaved;
use crate::budget::{shadow_edges, shadow_maps, SHADOW_KERNELS};
use crate::conform::shadows::{scene, ShadowCase};
use crate::metrics::{error_stats, to_linear};
use crate::names::Named as _;
use crate::scene::Shadows;
use crate::shading::Preset;
use crate::{DrawOptions, Renderer, Result};

/// The lights the shadow rows run under.
pub const CASES: [ShadowCase; 3] = [ShadowCase::Directional, ShadowCase::Spot, ShadowCase::Point];

/// One configuration: its map and filter (0 and 0: no shadows), its time and its error.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct ShadowRow {
    /// The light ([`CASES`]: `directional`, `spot`, `point`).
    pub case: String,
    /// Light views drawn (a point light's six).
    pub views: usize,
    /// Texels along a side of the map; 0 without shadows.
    pub resolution: u32,
    /// PCF taps along a side; 0 without shadows.
    pub kernel: u32,
    /// Output width and height.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// Median submit-to-fence time, ms.
    pub median_ms: f64,
    /// First quartile, ms.
    pub q1_ms: f64,
    /// Third quartile, ms.
    pub q3_ms: f64,
    /// RMSE over all pixels against the exact shadows.
    pub rmse: f64,
    /// Largest per-channel difference, same comparison.
    pub max_error: f64,
    /// Pixels more than 4/255 from the exact image in some channel.
    pub pixels_off: usize,
    /// The RMSE of the same view without shadows against the reference without them: the
    /// error that is not the shadows'.
    pub rest_rmse: f64,
    /// The shadow edges' summed weight ([`crate::budget::ShadowEdge`]).
    pub edge_weight: f64,
    /// Their texel width in pixels times the map's resolution, weighted by edge.
    pub texel_px_res: f64,
}

impl ShadowRow {
    /// The shadow maps' own MSE: the row's, less what the scene without shadows errs.
    pub fn shadow_mse(&self) -> f64 {
        (self.rmse * self.rmse - self.rest_rmse * self.rest_rmse).max(0.0)
    }
}

/// The shadow rows at `size` under every light of [`CASES`], `frames` timed rounds after
/// `warmup`, saying each light as it starts.
pub fn rows(
    r: &mut Renderer,
    size: (u32, u32),
    (frames, warmup): (usize, usize),
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<ShadowRow>> {
    let mut out = Vec::new();
    for (i, case) in CASES.into_iter().enumerate() {
        progress(i, CASES.len(), &format!("shadows: the {} light", case.name()));
        out.extend(case_rows(r, case, size, frames, warmup)?);
    }
    progress(CASES.len(), CASES.len(), "done");
    Ok(out)
}

fn case_rows(
    r: &mut Renderer,
    case: ShadowCase,
    size: (u32, u32),
    frames: usize,
    warmup: usize,
) -> Result<Vec<ShadowRow>> {
    let mut shadowed = scene(case, Preset::BlinnPhong, Shadows::default())?;
    shadowed.size = size;
    let views = Shadows::default().views(&shadowed).len();
    let mut configs = vec![(0, 0)];
    configs.extend(shadow_maps(views).flat_map(|n| SHADOW_KERNELS.map(|k| (n, k))));
    let edges = shadow_edges(&shadowed);
    let edge_weight: f64 = edges.iter().map(|e| e.weight).sum();
    let texel_px_res = edges.iter().map(|e| e.weight * e.texel_px_res).sum::<f64>() / edge_weight.max(1e-30);
    let mut scenes = Vec::new();
    for &(resolution, kernel) in &configs {
        let mut s = shadowed.clone();
        s.shadows = (resolution > 0).then_some(Shadows {
            resolution,
            kernel,
            ..Default::default()
        });
        scenes.push(s);
    }
    let prepared = (scenes.iter()).map(|s| r.prepare(s)).collect::<Result<Vec<_>>>()?;
    let refs: Vec<&crate::Prepared> = prepared.iter().collect();
    let timed = time_interleaved(r, &refs, warmup, frames, DrawOptions::default())?;
    // The exact image: the shadowed scene's reference (every configuration's is the same);
    // and the scene without shadows against its own, for the error that is not theirs.
    let exact = crate::reference::rasterize(&shadowed);
    let unshadowed = crate::reference::rasterize(&scenes[0]);
    let (w, h) = size;
    let rest_rmse = error_stats(w, h, &to_linear(&timed[0].last.to_rgb8()), &unshadowed.color, None).rmse;
    let mut out = Vec::new();
    for ((resolution, kernel), t) in configs.into_iter().zip(timed) {
        let actual = to_linear(&t.last.to_rgb8());
        let stats = error_stats(w, h, &actual, &exact.color, None);
        let pixels_off = (actual.iter().zip(&exact.color))
            .filter(|(a, e)| (*(*a) - **e).abs().max_element() > 4.0 / 255.0)
            .count();
        out.push(ShadowRow {
            case: case.name().to_string(),
            views,
            resolution,
            kernel,
            width: w,
            height: h,
            median_ms: t.wall.1,
            q1_ms: t.wall.0,
            q3_ms: t.wall.2,
            rmse: stats.rmse,
            max_error: stats.max,
            pixels_off,
            rest_rmse,
            edge_weight,
            texel_px_res,
        });
    }
    Ok(out)
}

/// The rows as a Markdown table, with the device they ran on.
pub fn markdown(rows: &[ShadowRow], device: &str) -> String {
    let mut s = format!(
        "Shadow maps on the sphere over a plane, {}x{}, on {device}: the median frame \
         (interquartile range) and the error against the exact shadows.\n\n\
         | light | map | PCF | median ms (IQR) | RMSE | max | px beyond 4/255 |\n|---|---|---|---|---|---|---|\n",
        rows.first().map_or(0, |r| r.width),
        rows.first().map_or(0, |r| r.height)
    );
    for r in rows {
        let (map, pcf) = match r.resolution {
            0 => ("no shadows".to_string(), "–".to_string()),
            n => (format!("{n}²"), format!("{0}×{0}", r.kernel)),
        };
        s.push_str(&format!(
            "| {} | {map} | {pcf} | {:.1} ({:.1}–{:.1}) | {:.4} | {:.3} | {} |\n",
            r.case, r.median_ms, r.q1_ms, r.q3_ms, r.rmse, r.max_error, r.pixels_off
        ));
    }
    s
}
