//! `ashade bench --shadows`: what a shadow map's resolution and filter cost and how far its
//! image lies from the exact shadows, on the sphere over a plane (`conform::shadows`) under
//! its distant light: every configuration, and the scene without shadows, timed interleaved
//! in one renderer, each last frame against the reference rasteriser's exact shadow rays.

use serde::Serialize;

use super::time_interleaved;
use crate::conform::shadows::{scene, ShadowCase};
use crate::metrics::{error_stats, to_linear};
use crate::scene::Shadows;
use crate::shading::Preset;
use crate::{DrawOptions, Renderer, Result};

/// The map sizes the shadow rows run.
pub const RESOLUTIONS: [u32; 5] = [256, 512, 1024, 2048, 4096];
/// The PCF kernels they run.
pub const KERNELS: [u32; 3] = [1, 3, 5];

/// One configuration: its map and filter (0 and 0: no shadows), its time and its error.
#[derive(Clone, Debug, Serialize)]
pub struct ShadowRow {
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
}

/// The shadow rows at `size`, `frames` timed rounds after `warmup`.
pub fn rows(r: &mut Renderer, size: (u32, u32), frames: usize, warmup: usize) -> Result<Vec<ShadowRow>> {
    let mut configs = vec![(0, 0)];
    configs.extend(RESOLUTIONS.iter().flat_map(|&n| KERNELS.map(|k| (n, k))));
    let mut scenes = Vec::new();
    for &(resolution, kernel) in &configs {
        let mut s = scene(ShadowCase::Directional, Preset::BlinnPhong, Shadows::default())?;
        s.size = size;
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
    // The exact image: the shadowed scene's reference (every configuration's is the same).
    let mut exact_scene = scenes[1].clone();
    exact_scene.shadows = Some(Shadows::default());
    let exact = crate::reference::rasterize(&exact_scene);
    let (w, h) = size;
    let mut out = Vec::new();
    for ((resolution, kernel), t) in configs.into_iter().zip(timed) {
        let actual = to_linear(&t.last.to_rgb8());
        let stats = error_stats(w, h, &actual, &exact.color, None);
        let pixels_off = (actual.iter().zip(&exact.color))
            .filter(|(a, e)| (*(*a) - **e).abs().max_element() > 4.0 / 255.0)
            .count();
        out.push(ShadowRow {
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
        });
    }
    Ok(out)
}

/// The rows as a Markdown table, with the device they ran on.
pub fn markdown(rows: &[ShadowRow], device: &str) -> String {
    let mut s = format!(
        "Shadow maps on the sphere over a plane under a distant light, {}x{}, on {device}: the median frame \
         (interquartile range) and the error against the exact shadows.\n\n\
         | map | PCF | median ms (IQR) | RMSE | max | px beyond 4/255 |\n|---|---|---|---|---|---|\n",
        rows.first().map_or(0, |r| r.width),
        rows.first().map_or(0, |r| r.height)
    );
    for r in rows {
        let (map, pcf) = match r.resolution {
            0 => ("no shadows".to_string(), "–".to_string()),
            n => (format!("{n}²"), format!("{0}×{0}", r.kernel)),
        };
        s.push_str(&format!(
            "| {map} | {pcf} | {:.1} ({:.1}–{:.1}) | {:.4} | {:.3} | {} |\n",
            r.median_ms, r.q1_ms, r.q3_ms, r.rmse, r.max_error, r.pixels_off
        ));
    }
    s
}
