//! `ashade bench`: what each mode costs and how accurate it is, over tessellation, MSAA and
//! output size, on the canonical sphere against the exact ground truth.
//!
//! For every configuration: prepare (upload, and pipeline creation the first time a mode and
//! sample count appear — lavapipe compiles shaders there) and one first frame. Then, for each
//! tessellation, size and sample count, every mode's frames are interleaved: `warmup` rounds
//! thrown away, then `frames` timed rounds of one frame per mode, so the modes' times are
//! taken under the same machine load and compare. Of each mode's frames the median and
//! quartiles of the submit-to-fence wall time are kept, and of the GPU timestamps where the
//! queue has them. A
//! clear-only frame of the same size (the same pass, copy and readback, no draws) is timed
//! the same way, so the cost of drawing is what lies above it.
//!
//! Error is measured on the last frame against the exact sphere two ways: over all pixels
//! against the box-filtered (supersampled) exact image — what a viewer sees, and what MSAA
//! improves — and, with one sample, over the pixels both cover against the exact value at each
//! pixel centre: the shading error alone, from which the convergence order is fitted.

mod report;
pub mod shadows;

pub use report::{markdown, pareto, plot, write_csv, write_markdown, write_rows};

use std::time::Duration;

use serde::Serialize;

use crate::metrics::EIGHT_BIT_FLOOR;
use crate::reference::frame_error;
use crate::reference::{exact_supersampled, RefImage};
use crate::shading::Preset;
use crate::stats::quartiles;
use crate::{DrawOptions, Renderer, Result, Scene};

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// Modes.
    pub presets: Vec<Preset>,
    /// Sphere stacks.
    pub tessellations: Vec<u32>,
    /// MSAA sample counts (those the device lacks are skipped and reported).
    pub samples: Vec<u32>,
    /// Output sizes.
    pub sizes: Vec<(u32, u32)>,
    /// Timed frames per configuration.
    pub frames: usize,
    /// Frames drawn and thrown away after the first.
    pub warmup: usize,
    /// Points per axis of the box-filtered exact image.
    pub supersample: u32,
}

impl BenchConfig {
    /// Every mode × 4…256 stacks × 1, 4, 8 samples × 512² and 1920×1080.
    pub fn full() -> BenchConfig {
        BenchConfig {
            presets: Preset::ALL.to_vec(),
            tessellations: vec![4, 8, 16, 32, 64, 128, 256],
            samples: vec![1, 4, 8],
            sizes: vec![(512, 512), (1920, 1080)],
            frames: 15,
            warmup: 3,
            supersample: 4,
        }
    }

    /// A couple of minutes on lavapipe: every mode × 4…256 stacks at 512², 1 and 4 samples.
    pub fn quick() -> BenchConfig {
        BenchConfig {
            tessellations: vec![4, 16, 64, 256],
            samples: vec![1, 4],
            sizes: vec![(512, 512)],
            frames: 7,
            warmup: 2,
            ..BenchConfig::full()
        }
    }
}

/// One measured configuration; the columns of bench.csv.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct BenchRow {
    /// Mode (preset name), or `clear-only`.
    pub mode: String,
    /// Sphere stacks (0 for clear-only).
    pub stacks: u32,
    /// Samples per pixel.
    pub samples: u32,
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// Triangles drawn.
    pub triangles: usize,
    /// Pipelines the renderer had created by the end of this configuration.
    pub pipelines: usize,
    /// Bytes uploaded to the GPU to prepare the scene.
    pub uploaded_bytes: u64,
    /// Time to prepare (upload; pipeline creation the first time), ms.
    pub prepare_ms: f64,
    /// The first frame after preparing, ms (includes any shader compile deferred to it).
    pub first_frame_ms: f64,
    /// Median submit-to-fence time of the timed frames, ms.
    pub median_ms: f64,
    /// First quartile, ms.
    pub q1_ms: f64,
    /// Third quartile, ms.
    pub q3_ms: f64,
    /// Median GPU timestamp interval, ms, where timestamps are available.
    pub gpu_median_ms: Option<f64>,
    /// Median of the clear-only frame of this size and sample count, ms.
    pub clear_only_ms: f64,
    /// RMSE over all pixels against the box-filtered exact image.
    pub rmse: f64,
    /// Largest per-channel difference over all pixels, same comparison.
    pub max_error: f64,
    /// PSNR of `rmse`, dB.
    pub psnr: f64,
    /// FLIP mean, same comparison.
    pub flip_mean: f64,
    /// One sample only: RMSE over the pixels both cover against the exact centre values.
    pub shading_rmse: Option<f64>,
    /// One sample only: pixels the render covers that the exact sphere does not.
    pub only_render: Option<usize>,
    /// One sample only: pixels the exact sphere covers that the render does not.
    pub only_exact: Option<usize>,
}

/// A fitted order of convergence: error ∝ stacks^(−order).
#[derive(Clone, Debug, Serialize)]
pub struct Convergence {
    /// Mode.
    pub mode: String,
    /// Output size.
    pub width: u32,
    /// Output size.
    pub height: u32,
    /// The fitted order (slope of −log error against log stacks).
    pub order: f64,
    /// Stacks used in the fit.
    pub stacks: Vec<u32>,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Timed frames of one prepared scene.
pub struct Timed {
    /// (q1, median, q3) of the submit-to-fence times, ms.
    pub wall: (f64, f64, f64),
    /// The median GPU timestamp interval, ms, where the queue has timestamps.
    pub gpu: Option<f64>,
    /// The last frame drawn.
    pub last: crate::Frame,
}

/// Times `frames` draws after `warmup` (submit-to-fence and GPU timestamps).
fn time_frames(
    r: &mut Renderer,
    p: &crate::Prepared,
    warmup: usize,
    frames: usize,
    options: DrawOptions,
) -> Result<Timed> {
    let mut timed = time_interleaved(r, &[p], warmup, frames, options)?;
    timed.pop().ok_or(crate::Error::Internal("no frame timed".into()))
}

/// The orders of interleaved rounds: each round draws every one of `n` variants once, in an
/// order shuffled afresh (seeded, so a run repeats), so that every variant follows every other
/// about equally often. A frame's time depends on the frame before it (docs/bench/README.md),
/// so a fixed order, or one merely rotated (which keeps each variant's predecessor), charges
/// that to whichever variant follows the heaviest.
pub struct Rounds {
    rng: fastrand::Rng,
    order: Vec<usize>,
}

impl Rounds {
    /// Rounds of `n` variants.
    pub fn new(n: usize) -> Rounds {
        Rounds {
            rng: fastrand::Rng::with_seed(0x00a5_ade0),
            order: (0..n).collect(),
        }
    }

    /// The next round's order.
    pub fn next_order(&mut self) -> &[usize] {
        self.rng.shuffle(&mut self.order);
        &self.order
    }
}

/// Times `frames` rounds after `warmup` rounds, each round one frame of every prepared scene
/// in a shuffled order ([`Rounds`]), so that whatever the machine does meanwhile falls on all
/// of them alike: the way to compare two variants' frame times.
pub fn time_interleaved(
    r: &mut Renderer,
    prepared: &[&crate::Prepared],
    warmup: usize,
    frames: usize,
    options: DrawOptions,
) -> Result<Vec<Timed>> {
    for _ in 0..warmup {
        for p in prepared {
            r.draw_with(p, options)?;
        }
    }
    let n = prepared.len();
    let (mut wall, mut gpu) = (vec![Vec::new(); n], vec![Vec::new(); n]);
    let mut last: Vec<Option<crate::Frame>> = (0..n).map(|_| None).collect();
    let mut rounds = Rounds::new(n);
    for _ in 0..frames.max(1) {
        for &k in rounds.next_order() {
            let f = r.draw_with(prepared[k], options)?;
            wall[k].push(ms(f.gpu_wall));
            if let Some(t) = f.gpu_time {
                gpu[k].push(ms(t));
            }
            last[k] = Some(f);
        }
    }
    wall.into_iter()
        .zip(gpu)
        .zip(last)
        .map(|((wall, gpu), last)| {
            Ok(Timed {
                wall: quartiles(wall),
                gpu: (!gpu.is_empty()).then(|| quartiles(gpu).1),
                last: last.ok_or(crate::Error::Internal("no frame timed".into()))?,
            })
        })
        .collect()
}

/// The canonical scene for one configuration.
pub fn scene_for(preset: Preset, stacks: u32, samples: u32, size: (u32, u32)) -> Result<Scene> {
    let mut scene = Scene::lecture_sphere(stacks)?;
    scene.size = size;
    scene.samples = samples;
    scene.set_preset(preset);
    // The exact image has no outline; Gooch is measured on its shading.
    scene.set_silhouettes(None);
    scene.warnings.clear();
    Ok(scene)
}

/// Runs the benchmark. `progress(done, total, what)` is called before each configuration;
/// `skipped` receives a line for each one the device cannot run.
pub fn run(
    r: &mut Renderer,
    cfg: &BenchConfig,
    progress: &mut dyn FnMut(usize, usize, &str),
    skipped: &mut dyn FnMut(String),
) -> Result<Vec<BenchRow>> {
    let total = cfg.sizes.len() * cfg.samples.len() * (1 + cfg.tessellations.len());
    let mut done = 0;
    let mut rows = Vec::new();
    let supported = r.supported_sample_counts();
    for &size in &cfg.sizes {
        // Exact images depend on the lighting model (and texture), not on tessellation.
        let mut exact = ExactCache::default();
        for &samples in &cfg.samples {
            if !supported.contains(&samples) {
                skipped(format!(
                    "{samples} samples at {}x{}: not supported by this device",
                    size.0, size.1
                ));
                done += 1 + cfg.tessellations.len();
                continue;
            }
            progress(done, total, &format!("clear-only {}x{} {samples}x", size.0, size.1));
            done += 1;
            let clear = clear_row(r, cfg, size, samples)?;
            let clear_ms = clear.median_ms;
            rows.push(clear);
            // Every mode's frames of one tessellation interleaved, so their times compare.
            for &stacks in &cfg.tessellations {
                progress(
                    done,
                    total,
                    &format!("every mode, {stacks} stacks {}x{} {samples}x", size.0, size.1),
                );
                done += 1;
                rows.extend(cell_rows(r, cfg, &mut exact, (stacks, samples, size), clear_ms)?);
            }
        }
    }
    // Rows mode by mode, as the tables and plots list them.
    let rank = |r: &BenchRow| {
        let size = cfg.sizes.iter().position(|s| *s == (r.width, r.height));
        let samples = cfg.samples.iter().position(|&s| s == r.samples);
        let mode = cfg.presets.iter().position(|p| p.name() == r.mode).map_or(0, |i| i + 1);
        let stacks = cfg.tessellations.iter().position(|&s| s == r.stacks);
        (size, samples, mode, stacks)
    };
    rows.sort_by_key(rank);
    progress(total, total, "done");
    Ok(rows)
}

/// The exact images of one output size, per lighting model (box-filtered and at pixel
/// centres): they do not depend on tessellation or samples.
#[derive(Default)]
struct ExactCache(Vec<(crate::shading::Shading, RefImage, RefImage)>);

impl ExactCache {
    /// The exact images for `scene`'s lighting model, computed the first time.
    fn get(&mut self, scene: &Scene, supersample: u32) -> Result<(&RefImage, &RefImage)> {
        let key = crate::shading::Shading {
            interpolation: crate::shading::Interpolation::Pixel,
            ..scene.objects[0].shading
        };
        let missing = || crate::Error::Internal("no exact image for the bench scene".into());
        let i = match self.0.iter().position(|(k, _, _)| *k == key) {
            Some(i) => i,
            None => {
                let boxed = exact_supersampled(scene, supersample).ok_or_else(missing)?;
                let centre = exact_supersampled(scene, 1).ok_or_else(missing)?;
                self.0.push((key, boxed, centre));
                self.0.len() - 1
            }
        };
        let (_, boxed, centre) = &self.0[i];
        Ok((boxed, centre))
    }
}

/// The clear-only frame of `size` at `samples`: the pass, copy and readback with no draws.
fn clear_row(r: &mut Renderer, cfg: &BenchConfig, size: (u32, u32), samples: u32) -> Result<BenchRow> {
    let base = scene_for(Preset::Flat, 4, samples, size)?;
    let prepared = r.prepare(&base)?;
    let clear = DrawOptions {
        clear_only: true,
        ..DrawOptions::default()
    };
    let t = time_frames(r, &prepared, cfg.warmup, cfg.frames, clear)?;
    let (q1, median, q3) = t.wall;
    Ok(BenchRow {
        mode: "clear-only".into(),
        stacks: 0,
        samples,
        width: size.0,
        height: size.1,
        triangles: 0,
        pipelines: r.pipelines_created(),
        uploaded_bytes: 0,
        prepare_ms: 0.0,
        first_frame_ms: 0.0,
        median_ms: median,
        q1_ms: q1,
        q3_ms: q3,
        gpu_median_ms: t.gpu,
        clear_only_ms: median,
        rmse: f64::NAN,
        max_error: f64::NAN,
        psnr: f64::NAN,
        flip_mean: f64::NAN,
        shading_rmse: None,
        only_render: None,
        only_exact: None,
    })
}

/// Every mode at one (stacks, samples, size): each prepared and drawn once, then their frames
/// interleaved, then each last frame measured against the exact images.
fn cell_rows(
    r: &mut Renderer,
    cfg: &BenchConfig,
    exact: &mut ExactCache,
    (stacks, samples, size): (u32, u32, (u32, u32)),
    clear_ms: f64,
) -> Result<Vec<BenchRow>> {
    let mut cell = Vec::with_capacity(cfg.presets.len());
    for &preset in &cfg.presets {
        let scene = scene_for(preset, stacks, samples, size)?;
        exact.get(&scene, cfg.supersample)?;
        let t0 = std::time::Instant::now();
        let prepared = r.prepare(&scene)?;
        let prepare_ms = ms(t0.elapsed());
        let t1 = std::time::Instant::now();
        r.draw(&prepared)?;
        let first_frame_ms = ms(t1.elapsed());
        cell.push((
            preset,
            scene,
            prepared,
            prepare_ms,
            first_frame_ms,
            r.pipelines_created(),
        ));
    }
    let options = DrawOptions {
        coverage: samples == 1,
        ..DrawOptions::default()
    };
    let refs: Vec<&crate::Prepared> = cell.iter().map(|c| &c.2).collect();
    let timed = time_interleaved(r, &refs, cfg.warmup, cfg.frames, options)?;
    let mut rows = Vec::with_capacity(cell.len());
    for ((preset, scene, prepared, prepare_ms, first_frame_ms, pipelines), t) in cell.into_iter().zip(timed) {
        let (boxed, centre) = exact.get(&scene, cfg.supersample)?;
        let (all, interior) = frame_error(&t.last, boxed, centre);
        let (q1, median, q3) = t.wall;
        rows.push(BenchRow {
            mode: preset.name(),
            stacks,
            samples,
            width: size.0,
            height: size.1,
            triangles: prepared.triangles(),
            pipelines,
            uploaded_bytes: prepared.uploaded_bytes(),
            prepare_ms,
            first_frame_ms,
            median_ms: median,
            q1_ms: q1,
            q3_ms: q3,
            gpu_median_ms: t.gpu,
            clear_only_ms: clear_ms,
            rmse: all.rmse,
            max_error: all.max,
            psnr: all.psnr,
            flip_mean: all.flip_mean,
            shading_rmse: interior.map(|s| s.rmse),
            only_render: interior.map(|s| s.only_actual),
            only_exact: interior.map(|s| s.only_expected),
        });
    }
    Ok(rows)
}

/// Fits the order of convergence of the shading error per mode and size (one sample), with
/// the 8-bit floor removed in quadrature; points within twice the floor are left out.
pub fn convergence(rows: &[BenchRow]) -> Vec<Convergence> {
    let mut out = Vec::new();
    let mut keys: Vec<(String, u32, u32)> = rows
        .iter()
        .filter(|r| r.samples == 1 && r.stacks > 0)
        .map(|r| (r.mode.clone(), r.width, r.height))
        .collect();
    keys.dedup();
    for (mode, w, h) in keys {
        let pts: Vec<(f64, f64, u32)> = rows
            .iter()
            .filter(|r| r.mode == mode && r.width == w && r.height == h && r.samples == 1 && r.stacks > 0)
            .filter_map(|r| {
                let e = r.shading_rmse?;
                let corrected = (e * e - EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR).max(0.0).sqrt();
                (e > 2.0 * EIGHT_BIT_FLOOR).then(|| ((r.stacks as f64).ln(), corrected.ln(), r.stacks))
            })
            .collect();
        if pts.len() < 2 {
            continue;
        }
        let line: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
        let Some((_, slope)) = crate::stats::line_fit(&line) else {
            continue;
        };
        out.push(Convergence {
            mode,
            width: w,
            height: h,
            order: -slope,
            stacks: pts.iter().map(|p| p.2).collect(),
        });
    }
    out
}
