//! `ashade-lab budget`: does the error budget choose well? Over a grid of cases (mesh,
//! mode, output size, camera distance) every configuration the chooser could pick is rendered
//! and measured — the sphere and the torus against their exact surface, OBJ meshes against
//! the full mesh drawn at 4×4 the resolution and box-filtered (16 samples a pixel, as the
//! exact image has); for each budget the chosen configuration's measured error is checked
//! against the budget, and its time against the cheapest measured configuration that meets
//! it (found by brute force over the same grid).

use std::collections::HashMap;
use std::sync::Arc;

use serde::Serialize;

use crate::ms;
use ashade::bench::{scene_for, BenchConfig};
use ashade::budget::{self, on_camera, Sampling, LOD_ERRORS, TESSELLATIONS};
use ashade::calibrate::full_mesh_reference;
use ashade::mesh::Mesh;
use ashade::reference::exact_supersampled;
use ashade::reference::frame_error;
use ashade::scene::{MeshSource, Scene};
use ashade::shading::Preset;
use ashade::stats::quartiles;
use ashade::{DrawOptions, Renderer, Result};

/// One case and budget.
#[derive(Clone, Debug, Serialize)]
pub struct BudgetRow {
    /// `sphere`, `torus` or an OBJ mesh's name (`spot`, `bunny`).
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
    /// What the chooser picked: stacks (segments; 0 for an OBJ mesh), level of detail (its
    /// error as a fraction of the extent; 0 for the full mesh or a procedural one) and samples.
    pub chosen_stacks: u32,
    /// Level of detail chosen.
    pub chosen_lod: f64,
    /// Samples chosen.
    pub chosen_samples: u32,
    /// Whether each sample is shaded.
    pub chosen_per_sample: bool,
    /// Its predicted RMSE.
    pub predicted: f64,
    /// Its measured RMSE against the exact surface.
    pub measured: f64,
    /// Its median frame time, ms.
    pub chosen_ms: f64,
    /// The cheapest measured configuration within the budget: stacks, level of detail, samples,
    /// ms (0 when none in the grid meets the budget).
    pub cheapest_stacks: u32,
    /// Level of detail of the cheapest.
    pub cheapest_lod: f64,
    /// Samples of the cheapest.
    pub cheapest_samples: u32,
    /// Whether the cheapest shades each sample.
    pub cheapest_per_sample: bool,
    /// Its median frame time, ms.
    pub cheapest_ms: f64,
}

impl BudgetRow {
    /// Whether the chosen configuration's measured error is within the budget.
    pub fn within(&self) -> bool {
        self.measured <= self.budget
    }
}

/// The meshes `--budget` runs by default: the two procedural ones and two real OBJ meshes
/// (Spot, closed and textured; the Stanford bunny, open, without texture coordinates, so it
/// has no textured case).
pub const BUDGET_MESHES: [&str; 4] = ["sphere", "torus", "spot", "bunny"];

/// The budgets of each case.
pub const BUDGETS: [f64; 3] = [0.02, 0.01, 0.006];

/// One configuration of a case: stacks (0 for an OBJ mesh), level of detail (0: full or
/// procedural), samples, measured RMSE, median frame ms.
type Measured = (u32, f32, Sampling, f64, f64);

/// Runs the grid (see the module docs): 3 sizes × 3 distances × every mode × `meshes` (names
/// from [`BUDGET_MESHES`]), with [`BUDGETS`] per case.
pub fn budget_grid(
    r: &mut Renderer,
    cfg: &BenchConfig,
    meshes: &[&str],
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<BudgetRow>> {
    let sizes = [(256, 256), (512, 512), (960, 540)];
    let distances = [2.5, 3.5, 6.0];
    let supported = r.supported_sample_counts();
    let counts: Vec<u32> = supported.iter().copied().filter(|&s| s <= 4).collect();
    // What the chooser may pick among, and so what the brute force searches too.
    let samples = Sampling::options(&counts, r.device().sample_rate_shading());
    let total = meshes.len() * Preset::ALL.len() * sizes.len() * distances.len();
    let mut built: HashMap<(&'static str, u32), Arc<Mesh>> = HashMap::new();
    let mut rows = Vec::new();
    let mut done = 0;
    for &mesh in meshes {
        let obj = obj_scene(mesh)?;
        for (preset, size, distance) in views(&sizes, &distances) {
            progress(
                done,
                total,
                &format!("budget: {mesh} {preset} {}x{} at {distance}", size.0, size.1),
            );
            done += 1;
            let base = solid_base(preset, size, distance, mesh)?;
            let (probe, measured) = match &obj {
                None => {
                    let mesh = if mesh == "torus" { "torus" } else { "sphere" };
                    let probe = case_scene(&base, mesh, 8, 1, &mut built)?;
                    (probe, measure_grid(r, cfg, &base, mesh, &samples, &mut built)?)
                }
                Some(o) => {
                    if preset == Preset::Textured && o.objects[0].mesh.texcoords.is_none() {
                        continue;
                    }
                    let probe = on_camera(o, &base, preset);
                    let measured = measure_lods(r, cfg, &probe, &samples)?;
                    (probe, measured)
                }
            };
            // The chooser measures an OBJ mesh's levels on thumbnails first, as `render` does.
            let calibration = if obj.is_some() {
                ashade::calibrate::calibrate(r, &probe, &samples, &mut |_, _, _| {})?
            } else {
                budget::Calibration::default()
            };
            for budget_e in BUDGETS {
                let choice = budget::choose_with(&probe, budget_e, &samples, &calibration);
                let picked = choice.objects.first();
                let n = picked.and_then(|o| o.tessellation).unwrap_or(0);
                let lod = picked.and_then(|o| o.lod).unwrap_or(0.0);
                let n = if obj.is_none() && n == 0 { 8 } else { n };
                let s = Sampling {
                    samples: choice.samples,
                    per_sample: choice.per_sample,
                };
                let Some(&(_, _, _, error, time)) = measured.iter().find(|m| m.0 == n && m.1 == lod && m.2 == s) else {
                    continue;
                };
                let cheapest = measured
                    .iter()
                    .filter(|m| m.3 <= budget_e)
                    .min_by(|a, b| a.4.total_cmp(&b.4))
                    .copied()
                    .unwrap_or((0, 0.0, Sampling::plain(0), f64::NAN, 0.0));
                rows.push(BudgetRow {
                    mesh: mesh.into(),
                    mode: preset.name(),
                    width: size.0,
                    height: size.1,
                    distance,
                    budget: budget_e,
                    chosen_stacks: n,
                    chosen_lod: lod as f64,
                    chosen_samples: s.samples,
                    chosen_per_sample: s.per_sample,
                    predicted: choice.predicted,
                    measured: error,
                    chosen_ms: time,
                    cheapest_stacks: cheapest.0,
                    cheapest_lod: cheapest.1 as f64,
                    cheapest_samples: cheapest.2.samples,
                    cheapest_per_sample: cheapest.2.per_sample,
                    cheapest_ms: cheapest.4,
                });
            }
        }
    }
    progress(total, total, "done");
    Ok(rows)
}

/// The canonical scene in `preset` at `size`, its camera `distance` from the object's centre:
/// straight on for the sphere and the OBJ meshes, from above the torus's plane (so its hole
/// shows). The mesh is set by [`case_scene`] or [`on_camera`].
pub(super) fn solid_base(preset: Preset, size: (u32, u32), distance: f64, mesh: &str) -> Result<Scene> {
    let mut base = scene_for(preset, 8, 1, size)?;
    let dir = if mesh == "torus" {
        glam::DVec3::new(0.0, 0.5, 1.0).normalize()
    } else {
        glam::DVec3::Z
    };
    base.camera.eye = dir * distance;
    Ok(base)
}

/// Every (mode, output size, camera distance) of a grid, modes outermost.
pub(super) fn views<'a>(
    sizes: &'a [(u32, u32)],
    distances: &'a [f64],
) -> impl Iterator<Item = (Preset, (u32, u32), f64)> + 'a {
    Preset::ALL.into_iter().flat_map(move |p| {
        sizes
            .iter()
            .flat_map(move |&s| distances.iter().map(move |&d| (p, s, d)))
    })
}

/// The OBJ scene of `mesh` (`spot`, `bunny`, `teapot` or `fandisk`, from `assets/models`), or
/// `None` for a procedural one.
pub(super) fn obj_scene(mesh: &str) -> Result<Option<Scene>> {
    let file = match mesh {
        "sphere" | "torus" => return Ok(None),
        "spot" => "spot/spot.obj",
        "bunny" => "stanford-bunny.obj",
        "teapot" => "teapot.obj",
        "fandisk" => "fandisk.obj",
        other => {
            return Err(ashade::Error::limit(
                "--meshes",
                other,
                "sphere, torus, spot, bunny, teapot or fandisk",
            ))
        }
    };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/models")
        .join(file);
    Scene::from_obj(&path).map(Some)
}

fn timed(r: &mut Renderer, cfg: &BenchConfig, scene: &Scene) -> Result<(f64, ashade::Frame)> {
    let p = r.prepare(scene)?;
    r.draw(&p)?;
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..cfg.frames.max(1) {
        let f = r.draw_with(&p, DrawOptions::default())?;
        times.push(ms(f.gpu_wall));
        last = Some(f);
    }
    let frame = last.ok_or_else(|| ashade::Error::Internal("no frame".into()))?;
    Ok((quartiles(times).1, frame))
}

/// Every level of detail the chooser can pick for `scene`'s OBJ mesh, and the full mesh, at
/// each of `samples`, measured against the full mesh's reference. Levels are simplified once
/// per call ([`budget::LodCache`]).
pub(super) fn measure_lods(
    r: &mut Renderer,
    cfg: &BenchConfig,
    scene: &Scene,
    samples: &[Sampling],
) -> Result<Vec<Measured>> {
    let (boxed, centre) = full_mesh_reference(r, scene)?;
    let full = scene.objects[0].mesh.clone();
    let mut measured = Vec::new();
    let lods = budget::LodCache::default();
    for lod in LOD_ERRORS.iter().map(|&e| Some(e)).chain([None]) {
        let mesh = match lod {
            None => full.clone(),
            Some(e) => lods.simplified(&full, e),
        };
        for &s in samples {
            let mut case = scene.clone();
            case.objects[0].mesh = mesh.clone();
            case.samples = s.samples;
            case.sample_shading = s.per_sample;
            let (time, frame) = timed(r, cfg, &case)?;
            let (all, _) = frame_error(&frame, &boxed, &centre);
            measured.push((0, lod.unwrap_or(0.0), s, all.rmse, time));
        }
    }
    Ok(measured)
}

/// `base` with `mesh` (`sphere` or `torus`) at `n` stacks (segments) and `s` samples; meshes
/// are built once per tessellation and shared through `built`.
pub(super) fn case_scene(
    base: &ashade::Scene,
    mesh: &'static str,
    n: u32,
    s: u32,
    built: &mut HashMap<(&'static str, u32), Arc<Mesh>>,
) -> Result<ashade::Scene> {
    let mut scene = base.clone();
    let source = if mesh == "torus" {
        MeshSource::Torus { segments: n }
    } else {
        MeshSource::Sphere { stacks: n }
    };
    let m = match built.get(&(mesh, n)) {
        Some(m) => m.clone(),
        None => {
            let m = Arc::new(ashade::scene::build_mesh(&source)?);
            built.insert((mesh, n), m.clone());
            m
        }
    };
    scene.objects[0].source = source;
    scene.objects[0].mesh = m;
    scene.samples = s;
    Ok(scene)
}

/// Every configuration the chooser can pick for `base`, measured against the exact surface.
fn measure_grid(
    r: &mut Renderer,
    cfg: &BenchConfig,
    base: &ashade::Scene,
    mesh: &'static str,
    samples: &[Sampling],
    built: &mut HashMap<(&'static str, u32), Arc<Mesh>>,
) -> Result<Vec<Measured>> {
    let missing = || ashade::Error::Internal("no exact image for the budget scene".into());
    let probe = case_scene(base, mesh, 8, 1, built)?;
    let boxed = exact_supersampled(&probe, 4).ok_or_else(missing)?;
    let centre = exact_supersampled(&probe, 1).ok_or_else(missing)?;
    let mut measured = Vec::new();
    for &n in &TESSELLATIONS {
        for &s in samples {
            let mut scene = case_scene(base, mesh, n, s.samples, built)?;
            scene.sample_shading = s.per_sample;
            let (time, frame) = timed(r, cfg, &scene)?;
            let (all, _) = frame_error(&frame, &boxed, &centre);
            measured.push((n, 0.0, s, all.rmse, time));
        }
    }
    Ok(measured)
}

/// A configuration as the table writes it: `64×4` (stacks × samples), `LOD 1/1024×4` or
/// `full×4` (an OBJ mesh's level of detail or the full mesh); `×4s` each sample shaded.
fn config(stacks: u32, lod: f64, samples: u32, per_sample: bool) -> String {
    let s = if per_sample { "s" } else { "" };
    match (stacks, lod) {
        (0, l) if l > 0.0 => format!("LOD 1/{:.0}×{samples}{s}", 1.0 / l),
        (0, _) => format!("full×{samples}{s}"),
        (n, _) => format!("{n}×{samples}{s}"),
    }
}

/// The median of chosen / cheapest frame time over `rows` whose budget some configuration
/// met, and how many those are.
fn median_time_ratio<'a>(rows: impl Iterator<Item = &'a BudgetRow>) -> (f64, usize) {
    let mut ratios: Vec<f64> = rows
        .filter(|r| r.cheapest_ms > 0.0)
        .map(|r| r.chosen_ms / r.cheapest_ms)
        .collect();
    ratios.sort_by(f64::total_cmp);
    (ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN), ratios.len())
}

/// Per mesh: (cases, within budget, within 1.5×, median chosen/cheapest time).
fn per_mesh(rows: &[BudgetRow]) -> Vec<(String, usize, usize, usize, f64)> {
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        if !names.contains(&r.mesh.as_str()) {
            names.push(&r.mesh);
        }
    }
    names
        .into_iter()
        .map(|m| {
            let of: Vec<&BudgetRow> = rows.iter().filter(|r| r.mesh == m).collect();
            (
                m.to_string(),
                of.len(),
                of.iter().filter(|r| r.within()).count(),
                of.iter().filter(|r| r.measured <= 1.5 * r.budget).count(),
                median_time_ratio(of.iter().copied()).0,
            )
        })
        .collect()
}

/// The summary and the table, as Markdown.
pub fn budget_markdown(rows: &[BudgetRow], device: &str) -> String {
    let within = rows.iter().filter(|r| r.within()).count();
    let within_15 = rows.iter().filter(|r| r.measured <= 1.5 * r.budget).count();
    let worst = rows.iter().map(|r| r.measured / r.budget).fold(0.0f64, f64::max);
    let (median, cases) = median_time_ratio(rows.iter());
    let mut md = format!(
        "Device: {device}. `ashade-lab budget`: for each case the chooser's configuration, \
         rendered and measured (RMSE over the image, box-filtered: against the exact surface for \
         the sphere and the torus, against the full mesh at 16 samples a pixel for OBJ meshes), \
         and the cheapest configuration of the grid whose measured error meets the budget \
         (`64×4`: stacks × samples; `×4s`: 4 samples, each shaded).\n\n\
         - cases within their budget: {within} of {} ({:.1}%); within 1.5× of it: {within_15}; \
         worst measured / budget: {worst:.2}\n\
         - chosen time / cheapest time meeting the budget: median {median:.2} over {} cases\n\n",
        rows.len(),
        100.0 * within as f64 / rows.len().max(1) as f64,
        cases
    );
    md += "| mesh | cases | within budget | within 1.5× | median chosen / cheapest time |\n|---|---:|---:|---:|---:|\n";
    for (m, n, w, w15, r) in per_mesh(rows) {
        md += &format!("| {m} | {n} | {w} | {w15} | {r:.2} |\n");
    }
    md += "\n| mesh | mode | size | distance | budget | chosen | predicted | measured | chosen ms | cheapest | cheapest ms |\n\
           |---|---|---|---:|---:|---|---:|---:|---:|---|---:|\n";
    for r in rows {
        md += &format!(
            "| {} | {} | {}x{} | {} | {} | {} | {:.5} | {:.5}{} | {:.2} | {} | {} |\n",
            r.mesh,
            r.mode,
            r.width,
            r.height,
            r.distance,
            r.budget,
            config(r.chosen_stacks, r.chosen_lod, r.chosen_samples, r.chosen_per_sample),
            r.predicted,
            r.measured,
            if r.within() { "" } else { " (over)" },
            r.chosen_ms,
            if r.cheapest_ms > 0.0 {
                config(
                    r.cheapest_stacks,
                    r.cheapest_lod,
                    r.cheapest_samples,
                    r.cheapest_per_sample,
                )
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
