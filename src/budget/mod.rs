//! An error budget: the cheapest tessellation, level of detail and sample count whose
//! predicted image error (RMSE, [`ErrorModel`]) is within a given E.
//!
//! The models' constants are compiled in (`fitted.rs`, written by `ashade-lab fit` from the
//! bench runs committed in `docs/bench/`), so the choice and `docs/bench/error-model.md` rest
//! on the same constants and nothing is fitted at render time. What it chooses:
//! - the stacks (segments) of each procedural sphere and torus, against the exact surface;
//! - a level of detail of each OBJ mesh (meshoptimizer's simplifier, [`crate::mesh::Mesh::simplified`]),
//!   against the full mesh. Where a device can draw them, every level is measured on two
//!   thumbnails of the view first ([`calibrate`], [`choose_with`]): the model below fails on
//!   scanned meshes. Without them it is predicted by [`LodModel`]: the full mesh's outline
//!   aliasing (the sphere's term, for the mesh's own silhouette length) plus the level's own
//!   error, a power law in ε·D/ρ (its surface within ε of the extent D, ρ the bounding radius)
//!   calibrated on other meshes than those `ashade-lab budget` checks it on;
//! - the MSAA sample count, one per image, among those the device offers, and whether each
//!   sample is shaded ([`Sampling`]; only measured objects can gain from it, the model does
//!   not know it).
//!
//! An object with one level only (a plane, a cube) takes its predicted error off the budget
//! first; each other object gets a share of what remains in proportion to its projected
//! area, and takes its coarsest level within that share. The choice is then made monotone: a
//! smaller budget never takes fewer samples nor a coarser level for any object than a larger
//! one does (see [`choose`]).
//!
//! Cost is predicted as a fixed part, pixels × samples, triangles, and triangles × samples
//! ([`CostModel`]), with the four weights fitted to the same bench run: only the order of the
//! candidates matters. A level of detail's triangle count
//! is estimated from one simplification of the mesh (triangles ∝ 1/ε, as for the sphere).

mod calibrate;
mod fitted;
mod levels;
mod model;
mod shadows;

use std::sync::OnceLock;

use crate::metrics::EIGHT_BIT_FLOOR;
use crate::scene::{MeshSource, Scene};
use calibrate::measured;
pub(crate) use calibrate::{carried, ObjectCalibration};
pub use calibrate::{needs_calibration, on_camera, Calibration, MEASURED_UP_TO};
pub use levels::{bounding_sphere, projected_radius, silhouette_px, LodCache, LOD_CACHE_ENTRIES};
use levels::{contrast, nearest_preset, options, Options};
pub use model::{canonical_radius_px, sag, CostModel, ErrorModel, LodModel, ModeModel, ShadowCost, ShadowKernel, View};
pub use shadows::{
    edges as shadow_edges, maps as shadow_maps, ShadowEdge, ShadowOption, MAX_BUDGET_ATLAS, SHADOW_KERNELS, SHADOW_MAPS,
};

/// Which error budget a render follows: the one rule every door (the command line, batches,
/// Python) reaches through [`crate::PrepareOptions`], so one scene gives one choice.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Budget {
    /// The scene's own `max_error`, choosing the sample count too; none where it has none.
    #[default]
    Scene,
    /// None, whatever the scene says.
    Off,
    /// Within `max_error`, choosing the sample count among the device's when
    /// `choose_samples`, else keeping the scene's (`--tessellation auto`).
    Within {
        /// The RMSE to stay within.
        max_error: f64,
        /// Whether the sample count is chosen too.
        choose_samples: bool,
    },
}

impl Budget {
    /// The RMSE and whether samples are chosen, for `scene`; an error for a budget that is
    /// not a positive number.
    pub fn resolve(self, scene: &Scene) -> crate::Result<Option<(f64, bool)>> {
        let asked = match self {
            Budget::Scene => scene.max_error.map(|e| (e, true)),
            Budget::Off => None,
            Budget::Within {
                max_error,
                choose_samples,
            } => Some((max_error, choose_samples)),
        };
        match asked {
            Some((e, _)) if !(e.is_finite() && e > 0.0) => {
                Err(crate::Error::limit("max_error", e, "a positive RMSE, e.g. 0.006"))
            }
            a => Ok(a),
        }
    }
}

/// The stacks (or torus segments) a budget chooses from.
pub const TESSELLATIONS: [u32; 13] = [4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256];

/// The levels of detail a budget chooses from for an OBJ mesh, coarsest first: how far (as a
/// fraction of the mesh's extent, meshoptimizer's unit) the simplified surface may lie from
/// the full one. Finer than the last, the full mesh is drawn.
pub const LOD_ERRORS: [f32; 8] = [
    1.0 / 64.0,
    1.0 / 128.0,
    1.0 / 256.0,
    1.0 / 512.0,
    1.0 / 1024.0,
    1.0 / 2048.0,
    1.0 / 4096.0,
    1.0 / 8192.0,
];

/// The budget `--tessellation auto` uses: at 512² one sample reaches it from 64 stacks on,
/// where every mode's error stops falling (see docs/bench/).
pub const DEFAULT_MAX_ERROR: f64 = 0.006;

/// The error model the budget predicts with (the constants of `fitted.rs`).
pub fn model() -> &'static ErrorModel {
    static MODEL: OnceLock<ErrorModel> = OnceLock::new();
    MODEL.get_or_init(fitted::error_model)
}

/// The level-of-detail models the budget predicts OBJ levels with, per mode.
pub fn lod_models() -> &'static [LodModel] {
    static MODELS: OnceLock<Vec<LodModel>> = OnceLock::new();
    MODELS.get_or_init(fitted::lod_models)
}

/// The cost model the budget orders candidates by.
pub fn cost_model() -> CostModel {
    fitted::COST
}

/// The shadow-edge model of each PCF kernel the budget chooses among.
pub fn shadow_model() -> &'static [ShadowKernel] {
    static MODEL: OnceLock<Vec<ShadowKernel>> = OnceLock::new();
    MODEL.get_or_init(fitted::shadow_model)
}

/// What shadow maps add to a frame, as the budget orders them.
pub fn shadow_cost() -> ShadowCost {
    fitted::SHADOW_COST
}

/// How each pixel is sampled: the MSAA sample count, and whether each sample is shaded
/// ([`Scene::sample_shading`]) or the pixel once.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Sampling {
    /// Samples per pixel.
    pub samples: u32,
    /// Whether the fragment shader runs per sample.
    pub per_sample: bool,
}

impl Sampling {
    /// `samples` per pixel, shaded once per pixel.
    pub fn plain(samples: u32) -> Sampling {
        Sampling {
            samples,
            per_sample: false,
        }
    }

    /// Each of `counts` shaded once per pixel.
    pub fn counts(counts: &[u32]) -> Vec<Sampling> {
        counts.iter().map(|&s| Sampling::plain(s)).collect()
    }

    /// What a budget chooses among on a device with sample counts `supported` (ascending):
    /// each count shaded once per pixel and then, where the device shades per sample
    /// (`per_sample`), the largest count shaded per sample — the only way to smooth what
    /// MSAA leaves to one shading a pixel (a minified texture, a sharp highlight).
    pub fn options(supported: &[u32], per_sample: bool) -> Vec<Sampling> {
        let mut all = Sampling::counts(supported);
        if let Some(&top) = supported.iter().filter(|&&s| s > 1).max() {
            if per_sample {
                all.push(Sampling {
                    samples: top,
                    per_sample: true,
                });
            }
        }
        all
    }
}

impl std::fmt::Display for Sampling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} sample(s)", self.samples)?;
        if self.per_sample {
            write!(f, ", each shaded")?;
        }
        Ok(())
    }
}

/// What the budget chose for one object.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectChoice {
    /// Object index in the scene.
    pub object: usize,
    /// The stacks (sphere) or segments (torus) chosen; `None` for any other mesh.
    pub tessellation: Option<u32>,
    /// For an OBJ mesh, the level of detail chosen ([`LOD_ERRORS`]); `None`: the full mesh
    /// (or not an OBJ mesh).
    pub lod: Option<f32>,
    /// The triangles it is drawn with (estimated for a level of detail until applied).
    pub triangles: f64,
    /// Its predicted share of the image's mean squared error.
    pub predicted_mse: f64,
    /// Its projected radius, pixels.
    pub radius_px: f64,
    /// Its silhouette's projected length against the circle of that radius (1 for the
    /// procedural solids).
    pub outline_scale: f64,
    /// The thumbnail its OBJ levels were measured on ([`calibrate`]); `None`: predicted by
    /// the model alone.
    pub measured_on: Option<(u32, u32)>,
}

/// What a budget chose for a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// The budget asked for.
    pub max_error: f64,
    /// Samples per pixel.
    pub samples: u32,
    /// Whether each sample is shaded ([`Scene::sample_shading`]).
    pub per_sample: bool,
    /// Per object.
    pub objects: Vec<ObjectChoice>,
    /// The predicted RMSE over the image.
    pub predicted: f64,
    /// The predicted cost, in the bench's milliseconds on its device (for ordering only).
    pub cost: f64,
    /// Whether the prediction meets the budget; if not, this is the best reachable.
    pub reachable: bool,
    /// The shadow maps chosen; `None` where the scene has none, where the model finds no
    /// shadow edge, or where no map fits the atlas the budget allows (the scene's own maps
    /// are then kept).
    pub shadows: Option<ShadowChoice>,
}

/// What a budget chose for the shadow maps.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowChoice {
    /// Texels along a side of each view's map.
    pub resolution: u32,
    /// PCF taps along a side.
    pub kernel: u32,
    /// Their edges' predicted share of the image's mean squared error.
    pub predicted_mse: f64,
    /// The shadow edges predicted ([`shadow_edges`]).
    pub edges: usize,
}

impl std::fmt::Display for Choice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "error budget {}: {}, predicted RMSE {:.5}{}",
            self.max_error,
            Sampling {
                samples: self.samples,
                per_sample: self.per_sample
            },
            self.predicted,
            if self.reachable {
                String::new()
            } else {
                " — the budget is below what this device can reach; rendering the best it can".into()
            }
        )?;
        if let Some(s) = &self.shadows {
            writeln!(
                f,
                "  shadows: {0}² maps, {1}; {2} shadow edge(s), predicted share of MSE {3:.2e}",
                s.resolution,
                match s.kernel {
                    1 => "1×1 PCF, the 2×2 filter alone".to_string(),
                    k => format!("{k}×{k} PCF"),
                },
                s.edges,
                s.predicted_mse
            )?;
        }
        for o in &self.objects {
            let what = match (o.tessellation, o.lod) {
                (Some(n), _) => format!("{n} stacks"),
                (None, Some(e)) => format!(
                    "level of detail within 1/{:.0} of its extent, {:.0} triangles",
                    1.0 / e,
                    o.triangles
                ),
                (None, None) => format!("its own mesh, {:.0} triangles", o.triangles),
            };
            let mut outline = if o.outline_scale > 1.0 {
                format!(", silhouette {:.1}× its circle", o.outline_scale)
            } else {
                String::new()
            };
            if let Some((w, h)) = o.measured_on {
                outline += &format!(", levels measured on a {w}x{h} thumbnail");
            }
            writeln!(
                f,
                "  object {}: {what} (projected radius {:.0} px{outline}, predicted share of MSE {:.2e})",
                o.object + 1,
                o.radius_px,
                o.predicted_mse
            )?;
        }
        Ok(())
    }
}

/// Everything the choice needs, computed once per scene.
struct Setup {
    samples: Vec<Sampling>,
    objects: Vec<(usize, Options)>,
    /// Σ R² over the objects with levels to choose: each gets the budget's share in
    /// proportion to its R².
    area: f64,
    pixels: f64,
    costs: CostModel,
    floor2: f64,
    /// The shadow configurations to choose among, coarse to fine (empty: none to choose).
    shadows: Vec<ShadowOption>,
    /// The shadow edges they were predicted from.
    edges: usize,
    /// Those edges' summed weight ([`ShadowEdge::weight`]).
    edge_weight: f64,
}

impl Setup {
    fn new(scene: &Scene, supported: &[Sampling], calibration: &Calibration) -> Setup {
        let model = model();
        let (w, h) = scene.size;
        // Shading each sample is not offered with shadow maps: on lavapipe it puts each sample's
        // position off its plane under a perspective camera, and the maps show acne.
        let supported: Vec<Sampling> = (supported.iter().copied())
            .filter(|s| !(s.per_sample && scene.shadows.is_some()))
            .collect();
        let samples: Vec<Sampling> = if supported.is_empty() {
            vec![Sampling::plain(1)]
        } else {
            supported
        };
        let fallback = model.modes.first();
        let edges = shadows::edges(scene);
        let mut objects: Vec<(usize, Options)> = scene
            .objects
            .iter()
            .enumerate()
            .filter_map(|(k, o)| {
                let m = model.mode(&nearest_preset(o).name()).or(fallback)?;
                let view = View {
                    width: w,
                    height: h,
                    radius_px: projected_radius(scene, o),
                };
                let outline_scale = match o.source {
                    MeshSource::Sphere { .. } | MeshSource::Torus { .. } => 1.0,
                    _ => (silhouette_px(scene, o) / (2.0 * std::f64::consts::PI * view.radius_px).max(1e-9)).max(1.0),
                };
                let mut options = options(o, m, view, (&samples, outline_scale), &calibration.lods);
                match calibration.object(k, &samples) {
                    Some(c) => measured(&mut options, c),
                    None => {
                        let contrast = contrast(o, scene.background);
                        options.share.iter_mut().flatten().for_each(|x| *x *= contrast);
                    }
                }
                Some((k, options))
            })
            .collect();
        let area = (objects.iter())
            .filter(|(_, o)| o.levels.len() > 1)
            .map(|(_, o)| o.radius_px * o.radius_px)
            .sum::<f64>()
            .max(1e-9);
        // A tessellated caster's shadow is a polygon too: each level carries its shadows'.
        for (k, o) in &mut objects {
            for (level, share) in o.levels.iter().zip(&mut o.share) {
                if let Some(n) = level.tessellation {
                    let own: f64 = edges.iter().filter(|e| e.object == *k).map(|e| e.polygon_mse(n)).sum();
                    share.iter_mut().for_each(|x| *x += own);
                }
            }
        }
        let floor = EIGHT_BIT_FLOOR;
        Setup {
            samples,
            objects,
            area,
            pixels: w as f64 * h as f64,
            costs: cost_model(),
            floor2: floor * floor,
            shadows: shadows::options(scene, &edges),
            edges: edges.len(),
            edge_weight: edges.iter().map(|e| e.weight).sum(),
        }
    }

    /// What the budget pays first at sample count `samples[k]`, whatever else is chosen: the
    /// objects with one level, and the shadow edges' aliasing.
    fn fixed_mse(&self, k: usize) -> f64 {
        let objects: f64 = (self.objects.iter())
            .filter(|(_, o)| o.levels.len() == 1)
            .map(|(_, o)| o.share[0][k])
            .sum();
        objects + self.shadow_aliasing(k)
    }

    /// The aliasing of the shadow edges at sample count `samples[k]`: a hard edge sampled
    /// once at a pixel's centre errs by c(f − [f > ½]) where the box filter has f of the
    /// pixel in shadow, c²/12 on average per pixel of edge; each shaded sample divides it.
    /// MSAA alone does not: the shadow is looked up once per pixel. Derived, not fitted.
    fn shadow_aliasing(&self, k: usize) -> f64 {
        let s = self.samples[k];
        let shaded = if s.per_sample { s.samples.max(1) } else { 1 };
        self.edge_weight / 12.0 / shaded as f64
    }

    /// The MSE the shadow option `j` takes from the budget (none without one).
    fn shadow_mse(&self, j: Option<usize>) -> f64 {
        j.map_or(0.0, |j| self.shadows[j].mse)
    }

    /// The shadow options' indices to try: each, or none where there are none.
    fn shadow_indices(&self) -> Vec<Option<usize>> {
        match self.shadows.len() {
            0 => vec![None],
            n => (0..n).map(Some).collect(),
        }
    }

    /// The choice with sample count `samples[k]`, level `levels[i]` for object `i` and shadow
    /// option `j`.
    fn evaluate(&self, max_error: f64, k: usize, levels: &[usize], j: Option<usize>, fine: bool) -> Choice {
        let sampling = self.samples[k];
        let samples = sampling.samples as f64;
        let mut mse = self.floor2 + self.shadow_mse(j) + self.shadow_aliasing(k);
        let mut cost = self.costs.frame_ms(self.pixels, samples, 0.0) + j.map_or(0.0, |j| self.shadows[j].cost);
        if sampling.per_sample {
            cost += self.costs.per_sample_shading_ms(self.pixels, samples);
        }
        let objects = self
            .objects
            .iter()
            .zip(levels)
            .map(|((object, o), &i)| {
                let level = o.levels[i];
                mse += o.share[i][k];
                cost += self.costs.frame_ms(0.0, samples, level.triangles) - self.costs.fixed;
                ObjectChoice {
                    object: *object,
                    tessellation: level.tessellation,
                    lod: level.lod,
                    triangles: level.triangles,
                    predicted_mse: o.share[i][k],
                    radius_px: o.radius_px,
                    outline_scale: o.outline_scale,
                    measured_on: o.measured_on,
                }
            })
            .collect();
        let predicted = mse.sqrt();
        Choice {
            max_error,
            samples: sampling.samples,
            per_sample: sampling.per_sample,
            objects,
            predicted,
            cost,
            reachable: fine && predicted <= max_error * (1.0 + 1e-9),
            shadows: j.map(|j| {
                let o = self.shadows[j];
                ShadowChoice {
                    resolution: o.resolution,
                    kernel: o.kernel,
                    predicted_mse: o.mse + self.shadow_aliasing(k),
                    edges: self.edges,
                }
            }),
        }
    }

    /// The cheapest choice whose every object is within its share of what `max_error` leaves
    /// after the shadow maps' (or, where no sample count and map allow that, the most
    /// accurate), as (sample index, levels, shadow option, choice).
    fn cheapest(&self, max_error: f64) -> Candidate {
        let mut best: Option<Candidate> = None;
        let mut most_accurate: Option<Candidate> = None;
        for j in self.shadow_indices() {
            let (b, m) = self.cheapest_with(max_error, j);
            if let Some(b) = b {
                if best.as_ref().is_none_or(|x| b.3.cost < x.3.cost) {
                    best = Some(b);
                }
            }
            if most_accurate.as_ref().is_none_or(|x| m.3.predicted < x.3.predicted) {
                most_accurate = Some(m);
            }
        }
        best.or(most_accurate).unwrap_or_else(|| {
            let j = self.shadows.len().checked_sub(1);
            (
                0,
                vec![0; self.objects.len()],
                j,
                self.evaluate(max_error, 0, &[], j, false),
            )
        })
    }

    /// [`Setup::cheapest`] with shadow option `j`: (the cheapest within the budget, if any;
    /// the most accurate).
    fn cheapest_with(&self, max_error: f64, j: Option<usize>) -> (Option<Candidate>, Candidate) {
        let budget2 = (max_error * max_error - self.floor2 - self.shadow_mse(j)).max(0.0);
        let mut best: Option<Candidate> = None;
        let mut most_accurate: Option<Candidate> = None;
        for k in 0..self.samples.len() {
            let left = budget2 - self.fixed_mse(k);
            let mut fine = left >= 0.0;
            let levels: Vec<usize> = self
                .objects
                .iter()
                .map(|(_, o)| {
                    if o.levels.len() == 1 {
                        return 0;
                    }
                    let allowed = left.max(0.0) * o.radius_px * o.radius_px / self.area;
                    match o.share.iter().position(|per_s| per_s[k] <= allowed) {
                        Some(i) => i,
                        None => {
                            fine = false;
                            o.levels.len() - 1
                        }
                    }
                })
                .collect();
            let c = self.evaluate(max_error, k, &levels, j, fine);
            if c.reachable && best.as_ref().is_none_or(|b| c.cost < b.3.cost) {
                best = Some((k, levels.clone(), j, c.clone()));
            }
            if most_accurate.as_ref().is_none_or(|b| c.predicted < b.3.predicted) {
                most_accurate = Some((k, levels, j, c));
            }
        }
        let fallback = || {
            (
                0,
                vec![0; self.objects.len()],
                j,
                self.evaluate(max_error, 0, &[], j, false),
            )
        };
        (best, most_accurate.unwrap_or_else(fallback))
    }

    /// The budgets at which [`Setup::cheapest`] can change its mind: where, beside some
    /// shadow option and at some sample count, what the fixed objects leave just fits some
    /// object's level in its share.
    fn breakpoints(&self) -> Vec<f64> {
        let mut b = Vec::new();
        for s in self.shadow_indices().into_iter().map(|j| self.shadow_mse(j)) {
            for k in 0..self.samples.len() {
                let base = self.floor2 + s + self.fixed_mse(k);
                b.push(base.sqrt());
                for (_, o) in self.objects.iter().filter(|(_, o)| o.levels.len() > 1) {
                    let scale = self.area / (o.radius_px * o.radius_px).max(1e-30);
                    b.extend(o.share.iter().map(|per_s| (base + per_s[k] * scale).sqrt()));
                }
            }
        }
        // Nudged up, so rounding cannot leave the level just outside its share.
        let mut b: Vec<f64> = (b.into_iter())
            .map(|e| e * (1.0 + 1e-9))
            .filter(|e| e.is_finite())
            .collect();
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }
}

/// The configuration of `scene` to render within `max_error`, with the sampling among
/// `supported` (coarsest first, as [`Sampling::options`] lists them). Where none is predicted within it, the best reachable.
///
/// With shadows, the map and kernel are chosen with the rest: each shadow option takes its
/// predicted MSE from the budget, the objects share what remains, and the cheapest whole is
/// taken.
///
/// The cheapest configuration is taken, then raised to be monotone: its sample count, each
/// object's level and the shadow option become the largest (finest) that the cheapest
/// configuration at any larger budget takes. The cheapest choice changes only where some
/// level just fits its share, so that maximum is over finitely many budgets, and a smaller
/// budget can never end with fewer samples, a coarser level or a coarser map than a larger
/// one. Raising any lowers the predicted error, so the result still meets the budget.
pub fn choose(scene: &Scene, max_error: f64, supported: &[Sampling]) -> Choice {
    choose_with(scene, max_error, supported, &Calibration::default())
}

/// [`choose`], with the OBJ objects' shares as `calibration` measured them (where it measured
/// them for `supported`) instead of as the model predicts.
pub fn choose_with(scene: &Scene, max_error: f64, supported: &[Sampling], calibration: &Calibration) -> Choice {
    let setup = Setup::new(scene, supported, calibration);
    let (k0, levels0, j0, first) = setup.cheapest(max_error);
    let (mut k, mut levels, mut j) = (k0, levels0.clone(), j0);
    for b in setup.breakpoints().into_iter().filter(|&b| b > max_error) {
        let (bk, blevels, bj, _) = setup.cheapest(b);
        k = k.max(bk);
        j = j.max(bj);
        for (l, bl) in levels.iter_mut().zip(blevels) {
            *l = (*l).max(bl);
        }
    }
    if (k, &levels, j) == (k0, &levels0, j0) {
        return first;
    }
    setup.evaluate(max_error, k, &levels, j, first.reachable)
}

/// (sample index, each object's level, shadow option, the choice they make).
type Candidate = (usize, Vec<usize>, Option<usize>, Choice);

/// Applies `choice` to `scene`: each procedural object's mesh rebuilt at its tessellation,
/// each OBJ mesh simplified to its level of detail (the choice's triangle counts then become
/// the real ones), and the sample count.
pub fn apply(scene: &mut Scene, choice: &mut Choice) -> crate::Result<()> {
    apply_with(scene, choice, &Calibration::default())
}

/// [`apply`], taking each measured level's mesh from `calibration` instead of simplifying
/// again.
pub fn apply_with(scene: &mut Scene, choice: &mut Choice, calibration: &Calibration) -> crate::Result<()> {
    for c in &mut choice.objects {
        let Some(o) = scene.objects.get_mut(c.object) else {
            continue;
        };
        match (c.tessellation, c.lod, &o.source) {
            (Some(n), _, MeshSource::Sphere { .. } | MeshSource::Torus { .. }) => {
                let source = match o.source {
                    MeshSource::Torus { .. } => MeshSource::Torus { segments: n },
                    _ => MeshSource::Sphere { stacks: n },
                };
                if o.source != source {
                    o.mesh = std::sync::Arc::new(crate::scene::build_mesh(&source)?);
                    o.source = source;
                }
            }
            (None, Some(e), MeshSource::File(_)) => {
                let lod = calibration
                    .mesh(c.object, e)
                    .unwrap_or_else(|| calibration.lods.simplified(&o.mesh, e));
                c.triangles = lod.triangle_count() as f64;
                o.mesh = lod;
            }
            _ => {}
        }
    }
    scene.samples = choice.samples;
    scene.sample_shading = choice.per_sample;
    if let (Some(s), Some(c)) = (&mut scene.shadows, &choice.shadows) {
        (s.resolution, s.kernel) = (c.resolution, c.kernel);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conform::shadows::ShadowCase;
    use crate::shading::Preset;

    fn canonical(preset: Preset) -> Scene {
        let mut s = Scene::lecture_sphere(8).unwrap();
        s.set_preset(preset);
        s.set_silhouettes(None);
        s
    }

    /// (samples, shaded per sample, shadow map), and every object's (stacks, level of detail).
    type Fineness = ((u32, bool, u32), Vec<(u32, u32)>);

    fn fineness(c: &Choice) -> Fineness {
        let levels = c
            .objects
            .iter()
            .map(|o| {
                let lod = o.lod.map_or(u32::MAX, |e| (1.0 / e) as u32);
                (o.tessellation.unwrap_or(0), lod)
            })
            .collect();
        let map = c.shadows.as_ref().map_or(0, |s| s.resolution);
        ((c.samples, c.per_sample, map), levels)
    }

    fn assert_monotone(name: &str, s: &Scene, samples: &[u32]) {
        let samples = &Sampling::options(samples, true);
        let mut last: Option<Fineness> = None;
        let budgets = (0..60).map(|i| 0.05 * 0.93f64.powi(i));
        for e in budgets {
            let c = choose(s, e, samples);
            if c.reachable {
                assert!(c.predicted <= e * (1.0 + 1e-9), "{name} {e}: {c}");
            }
            let now = fineness(&c);
            if let Some(last) = &last {
                let (a, b) = (now.0, last.0);
                assert!(
                    (a.0, a.1) >= (b.0, b.1) && a.2 >= b.2,
                    "{name}: budget {e} chose fewer samples or a coarser map: {now:?} after {last:?}"
                );
                for (a, b) in now.1.iter().zip(&last.1) {
                    assert!(
                        a.0 >= b.0 && a.1 >= b.1,
                        "{name}: budget {e} chose a coarser level: {now:?} after {last:?}"
                    );
                }
            }
            last = Some(now);
        }
    }

    #[test]
    fn a_smaller_budget_never_chooses_fewer_samples_nor_a_coarser_level() {
        // A smaller budget once traded stacks for samples. Every mode, one object and
        // several, with 1/4 and 1/2/4/8 samples.
        for preset in Preset::ALL {
            let s = canonical(preset);
            assert_monotone(&preset.name(), &s, &[1, 4]);
            assert_monotone(&preset.name(), &s, &[1, 2, 4, 8]);
            let mut two = s.clone();
            let mut far = two.objects[0].clone();
            far.source = MeshSource::Torus { segments: 8 };
            far.mesh = std::sync::Arc::new(crate::mesh::torus(8).unwrap());
            far.transform = glam::DMat4::from_translation(glam::DVec3::new(1.5, 0.0, -4.0));
            two.objects.push(far);
            assert_monotone(&preset.name(), &two, &[1, 4]);
        }
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/models/spot/spot.obj");
        for preset in [Preset::Flat, Preset::Phong, Preset::Textured] {
            let mut spot = Scene::from_obj(std::path::Path::new(path)).unwrap();
            spot.set_preset(preset);
            spot.set_silhouettes(None);
            assert_monotone("spot", &spot, &[1, 4]);
        }
        for case in [ShadowCase::Directional, ShadowCase::Spot, ShadowCase::Point] {
            for preset in [Preset::BlinnPhong, Preset::Gooch] {
                let mut s = crate::conform::shadows::scene(case, preset, crate::scene::Shadows::default()).unwrap();
                s.set_silhouettes(None);
                assert_monotone(&format!("{case:?} shadowed"), &s, &[1, 4]);
            }
        }
    }

    #[test]
    fn a_shadowed_scene_has_an_edge_per_light_and_maps_from_coarse_to_fine() {
        for case in [ShadowCase::Directional, ShadowCase::Spot, ShadowCase::Point] {
            let mut s =
                crate::conform::shadows::scene(case, Preset::BlinnPhong, crate::scene::Shadows::default()).unwrap();
            s.size = (512, 512);
            let edges = shadow_edges(&s);
            assert_eq!(edges.len(), 1, "{case:?}: {edges:?}");
            let e = edges[0];
            // The sphere's shadow on the plane, about a texel and a half wide at 256².
            assert_eq!((e.object, e.receiver), (0, 1), "{case:?}");
            assert!(
                e.weight > 0.0 && (1.0..3.0).contains(&(e.texel_px_res / 256.0)),
                "{case:?}: {e:?}"
            );
            let options = shadows::options(&s, &edges);
            assert!(!options.is_empty());
            for w in options.windows(2) {
                assert!(w[0].cost <= w[1].cost && w[0].mse > w[1].mse, "{case:?}: {options:?}");
            }
            // A point light's six views stop at 2048²: its atlas is 3 × 2 maps.
            let top = options.last().unwrap().resolution;
            assert_eq!(top, if case == ShadowCase::Point { 2048 } else { 4096 });
            // Without shadows, nothing to choose.
            s.shadows = None;
            assert!(shadow_edges(&s).is_empty() && choose(&s, 0.01, &Sampling::counts(&[1])).shadows.is_none());
        }
    }

    #[test]
    fn a_budget_below_the_floor_renders_the_best_reachable_and_says_so() {
        let s = canonical(Preset::Phong);
        let c = choose(&s, 0.0001, &Sampling::counts(&[1, 4]));
        assert!(!c.reachable);
        assert_eq!(c.samples, 4);
        assert_eq!(c.objects[0].tessellation, Some(256));
        assert!(c.to_string().contains("below what this device can reach"));
        let met = choose(&s, 0.006, &Sampling::counts(&[1, 4]));
        assert!(met.reachable && met.predicted <= 0.006);
    }

    #[test]
    fn every_modes_level_of_detail_errs_more_at_each_coarser_level() {
        // Over the levels the chooser picks from (the full mesh, then LOD_ERRORS finest to
        // coarsest), at one sample and at four, in a thumbnail and a large view.
        for preset in Preset::ALL {
            let sphere = model().mode(&preset.name()).expect("a sphere model per mode");
            let lod = lod_models()
                .iter()
                .find(|l| l.mode == preset.name())
                .expect("a level model per mode");
            for view in [View::canonical(192, 192), View::canonical(1024, 1024)] {
                for samples in [1, 4] {
                    let mut last = lod.share(sphere, 0.0, samples, view, 1.0);
                    for &e in LOD_ERRORS.iter().rev() {
                        let share = lod.share(sphere, e as f64, samples, view, 1.0);
                        assert!(
                            share > last,
                            "{}: level {e} predicts {share:e} ≤ {last:e}",
                            preset.name()
                        );
                        last = share;
                    }
                }
            }
        }
    }

    #[test]
    fn the_canonical_radius_is_the_benchs() {
        let s = Scene::lecture_sphere(8).unwrap();
        let r = projected_radius(&s, &s.objects[0]);
        assert!((r - canonical_radius_px(512)).abs() < 0.5, "{r}");
    }
}
