//! `ashade bench --budget`: does the error budget choose well? Over a grid of cases (mesh,
//! mode, output size, camera distance) every configuration the chooser could pick is rendered
//! and measured against the exact surface; for each budget the chosen configuration's
//! measured error is checked against the budget, and its time against the cheapest measured
//! configuration that meets it (found by brute force over the same grid).

use std::collections::HashMap;
use std::sync::Arc;

use serde::Serialize;

use super::{frame_error, ms, quartiles, scene_for, BenchConfig};
use crate::budget::{self, TESSELLATIONS};
use crate::mesh::Mesh;
use crate::reference::exact_supersampled;
use crate::scene::MeshSource;
use crate::shading::Preset;
use crate::{DrawOptions, Renderer, Result};

/// One case and budget.
#[derive(Clone, Debug, Serialize)]
pub struct BudgetRow {
    /// `sphere` or `torus`.
    pub mesh: String,
    /// Mode.
    pub mode: String,
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// Camera distance from the object's centre.
    pub distance: f64,
    /// The budget (RMSE).
    pub budget: f64,
    /// What the chooser picked: stacks (segments) and samples.
    pub chosen_stacks: u32,
    /// Samples chosen.
    pub chosen_samples: u32,
    /// Its predicted RMSE.
    pub predicted: f64,
    /// Its measured RMSE against the exact surface.
    pub measured: f64,
    /// Its median frame time, ms.
    pub chosen_ms: f64,
    /// The cheapest measured configuration within the budget: stacks, samples, ms (0 when none
    /// in the grid meets the budget).
    pub cheapest_stacks: u32,
    /// Samples of the cheapest.
    pub cheapest_samples: u32,
    /// Its median frame time, ms.
    pub cheapest_ms: f64,
}

impl BudgetRow {
    /// Whether the chosen configuration's measured error is within the budget.
    pub fn within(&self) -> bool {
        self.measured <= self.budget
    }
}

/// The grid `--budget` runs: 3 sizes × 3 distances × every mode × the sphere and the torus,
/// with `budgets` per case.
pub const BUDGETS: [f64; 3] = [0.02, 0.01, 0.006];

/// Runs the grid (see the module docs).
pub fn budget_grid(
    r: &mut Renderer,
    cfg: &BenchConfig,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<BudgetRow>> {
    let sizes = [(256, 256), (512, 512), (960, 540)];
    let distances = [2.5, 3.5, 6.0];
    let meshes = ["sphere", "torus"];
    let supported = r.supported_sample_counts();
    let samples: Vec<u32> = supported.iter().copied().filter(|&s| s <= 4).collect();
    let total = meshes.len() * Preset::ALL.len() * sizes.len() * distances.len();
    let mut built: HashMap<(&'static str, u32), Arc<Mesh>> = HashMap::new();
    let mut rows = Vec::new();
    let mut done = 0;
    for mesh in meshes {
        for preset in Preset::ALL {
            for size in sizes {
                for distance in distances {
                    progress(
                        done,
                        total,
                        &format!("budget: {mesh} {preset} {}x{} at {distance}", size.0, size.1),
                    );
                    done += 1;
                    let mut base = scene_for(preset, 8, 1, size)?;
                    let dir = if mesh == "torus" {
                        glam::DVec3::new(0.0, 0.5, 1.0).normalize()
                    } else {
                        glam::DVec3::Z
                    };
                    base.camera.eye = dir * distance;
                    let probe = case_scene(&base, mesh, 8, 1, &mut built)?;
                    let measured = measure_grid(r, cfg, &base, mesh, &samples, &mut built)?;
                    for budget_e in BUDGETS {
                        let choice = budget::choose(&probe, budget_e, &samples);
                        let n = choice.objects.first().and_then(|o| o.tessellation).unwrap_or(8);
                        let s = choice.samples;
                        let Some(&(_, _, error, time)) = measured.iter().find(|m| m.0 == n && m.1 == s) else {
                            continue;
                        };
                        let cheapest = measured
                            .iter()
                            .filter(|m| m.2 <= budget_e)
                            .min_by(|a, b| a.3.total_cmp(&b.3))
                            .copied()
                            .unwrap_or((0, 0, f64::NAN, 0.0));
                        rows.push(BudgetRow {
                            mesh: mesh.into(),
                            mode: preset.name().into(),
                            width: size.0,
                            height: size.1,
                            distance,
                            budget: budget_e,
                            chosen_stacks: n,
                            chosen_samples: s,
                            predicted: choice.predicted,
                            measured: error,
                            chosen_ms: time,
                            cheapest_stacks: cheapest.0,
                            cheapest_samples: cheapest.1,
                            cheapest_ms: cheapest.3,
                        });
                    }
                }
            }
        }
    }
    progress(total, total, "done");
    Ok(rows)
}

/// `base` with `mesh` (`sphere` or `torus`) at `n` stacks (segments) and `s` samples; meshes
/// are built once per tessellation and shared through `built`.
fn case_scene(
    base: &crate::Scene,
    mesh: &'static str,
    n: u32,
    s: u32,
    built: &mut HashMap<(&'static str, u32), Arc<Mesh>>,
) -> Result<crate::Scene> {
    let mut scene = base.clone();
    let source = if mesh == "torus" {
        MeshSource::Torus { segments: n }
    } else {
        MeshSource::Sphere { stacks: n }
    };
    let m = match built.get(&(mesh, n)) {
        Some(m) => m.clone(),
        None => {
            let m = Arc::new(crate::scene::build_mesh(&source)?);
            built.insert((mesh, n), m.clone());
            m
        }
    };
    scene.objects[0].source = source;
    scene.objects[0].mesh = m;
    scene.samples = s;
    Ok(scene)
}

/// Every configuration the chooser can pick for `base`: (stacks, samples, measured RMSE
/// against the exact surface, median frame ms).
fn measure_grid(
    r: &mut Renderer,
    cfg: &BenchConfig,
    base: &crate::Scene,
    mesh: &'static str,
    samples: &[u32],
    built: &mut HashMap<(&'static str, u32), Arc<Mesh>>,
) -> Result<Vec<(u32, u32, f64, f64)>> {
    let missing = || crate::Error::Internal("no exact image for the budget scene".into());
    let probe = case_scene(base, mesh, 8, 1, built)?;
    let boxed = exact_supersampled(&probe, 4).ok_or_else(missing)?;
    let centre = exact_supersampled(&probe, 1).ok_or_else(missing)?;
    let mut measured = Vec::new();
    for &n in &TESSELLATIONS {
        for &s in samples {
            let scene = case_scene(base, mesh, n, s, built)?;
            let p = r.prepare(&scene)?;
            r.draw(&p)?;
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..cfg.frames.max(1) {
                let f = r.draw_with(&p, DrawOptions::default())?;
                times.push(ms(f.gpu_wall));
                last = Some(f);
            }
            let frame = last.ok_or_else(|| crate::Error::Internal("no frame".into()))?;
            let (all, _) = frame_error(&frame, &boxed, &centre);
            measured.push((n, s, all.rmse, quartiles(times).1));
        }
    }
    Ok(measured)
}

/// The summary and the table, as Markdown.
pub fn budget_markdown(rows: &[BudgetRow], device: &str) -> String {
    let within = rows.iter().filter(|r| r.within()).count();
    let within_15 = rows.iter().filter(|r| r.measured <= 1.5 * r.budget).count();
    let mut ratios: Vec<f64> = rows
        .iter()
        .filter(|r| r.cheapest_ms > 0.0)
        .map(|r| r.chosen_ms / r.cheapest_ms)
        .collect();
    ratios.sort_by(f64::total_cmp);
    let median = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
    let mut md = format!(
        "Device: {device}. `ashade bench --budget`: for each case the chooser's configuration, \
         rendered and measured against the exact surface (RMSE over the image, box-filtered), \
         and the cheapest configuration of the grid whose measured error meets the budget.\n\n\
         - cases within their budget: {within} of {} ({:.1}%); within 1.5× of it: {within_15}\n\
         - chosen time / cheapest time meeting the budget: median {median:.2} over {} cases\n\n",
        rows.len(),
        100.0 * within as f64 / rows.len().max(1) as f64,
        ratios.len()
    );
    md += "| mesh | mode | size | distance | budget | chosen | predicted | measured | chosen ms | cheapest | cheapest ms |\n\
           |---|---|---|---:|---:|---|---:|---:|---:|---|---:|\n";
    for r in rows {
        md += &format!(
            "| {} | {} | {}x{} | {} | {} | {}×{} | {:.5} | {:.5}{} | {:.2} | {} | {} |\n",
            r.mesh,
            r.mode,
            r.width,
            r.height,
            r.distance,
            r.budget,
            r.chosen_stacks,
            r.chosen_samples,
            r.predicted,
            r.measured,
            if r.within() { "" } else { " (over)" },
            r.chosen_ms,
            if r.cheapest_ms > 0.0 {
                format!("{}×{}", r.cheapest_stacks, r.cheapest_samples)
            } else {
                "none".into()
            },
            if r.cheapest_ms > 0.0 {
                format!("{:.2}", r.cheapest_ms)
            } else {
                "–".into()
            },
        );
    }
    md
}
