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
//! Each object gets a share of the budget's squared error in proportion to its projected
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

use std::sync::OnceLock;

use crate::metrics::EIGHT_BIT_FLOOR;
use crate::scene::{MeshSource, Scene};
use calibrate::measured;
pub(crate) use calibrate::{carried, ObjectCalibration};
pub use calibrate::{needs_calibration, on_camera, Calibration, MEASURED_UP_TO};
pub use levels::{bounding_sphere, projected_radius, silhouette_px, LodCache, LOD_CACHE_ENTRIES};
use levels::{contrast, nearest_preset, options, Options};
pub use model::{canonical_radius_px, sag, CostModel, ErrorModel, LodModel, ModeModel, View};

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
    /// Σ R² over the objects: each gets the budget's share in proportion to its R².
    area: f64,
    pixels: f64,
    costs: CostModel,
    floor2: f64,
}

impl Setup {
    fn new(scene: &Scene, supported: &[Sampling], calibration: &Calibration) -> Setup {
        let model = model();
        let (w, h) = scene.size;
        let samples: Vec<Sampling> = if supported.is_empty() {
            vec![Sampling::plain(1)]
        } else {
            supported.to_vec()
        };
        let fallback = model.modes.first();
        let objects: Vec<(usize, Options)> = scene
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
        let area = objects
            .iter()
            .map(|(_, o)| o.radius_px * o.radius_px)
            .sum::<f64>()
            .max(1e-9);
        let floor = EIGHT_BIT_FLOOR;
        Setup {
            samples,
            objects,
            area,
            pixels: w as f64 * h as f64,
            costs: cost_model(),
            floor2: floor * floor,
        }
    }

    /// The choice with sample count `samples[k]` and level `levels[i]` for object `i`.
    fn evaluate(&self, max_error: f64, k: usize, levels: &[usize], fine: bool) -> Choice {
        let sampling = self.samples[k];
        let samples = sampling.samples as f64;
        let mut mse = self.floor2;
        let mut cost = self.costs.frame_ms(self.pixels, samples, 0.0);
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
        }
    }

    /// The cheapest choice whose every object is within its share of `max_error` (or, where
    /// no sample count allows that, the most accurate), as (sample index, levels, choice).
    fn cheapest(&self, max_error: f64) -> (usize, Vec<usize>, Choice) {
        let budget2 = (max_error * max_error - self.floor2).max(0.0);
        let mut best: Option<(usize, Vec<usize>, Choice)> = None;
        let mut most_accurate: Option<(usize, Vec<usize>, Choice)> = None;
        for k in 0..self.samples.len() {
            let mut fine = true;
            let levels: Vec<usize> = self
                .objects
                .iter()
                .map(|(_, o)| {
                    let allowed = budget2 * o.radius_px * o.radius_px / self.area;
                    match o.share.iter().position(|per_s| per_s[k] <= allowed) {
                        Some(i) => i,
                        None => {
                            fine = false;
                            o.levels.len() - 1
                        }
                    }
                })
                .collect();
            let c = self.evaluate(max_error, k, &levels, fine);
            if c.reachable && best.as_ref().is_none_or(|b| c.cost < b.2.cost) {
                best = Some((k, levels.clone(), c.clone()));
            }
            if most_accurate.as_ref().is_none_or(|b| c.predicted < b.2.predicted) {
                most_accurate = Some((k, levels, c));
            }
        }
        best.or(most_accurate)
            .unwrap_or_else(|| (0, vec![0; self.objects.len()], self.evaluate(max_error, 0, &[], false)))
    }

    /// The budgets at which [`Setup::cheapest`] can change its mind: where some object's
    /// level at some sample count just fits its share.
    fn breakpoints(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self
            .objects
            .iter()
            .flat_map(|(_, o)| {
                let scale = self.area / (o.radius_px * o.radius_px).max(1e-30);
                o.share
                    .iter()
                    .flatten()
                    // Nudged up, so rounding cannot leave the level just outside its share.
                    .map(move |&share| (self.floor2 + share * scale).sqrt() * (1.0 + 1e-9))
            })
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
/// The cheapest configuration is taken, then raised to be monotone: its sample count and each
/// object's level become the largest (finest) that the cheapest configuration at any larger
/// budget takes. The cheapest choice changes only where some level just fits its share, so
/// that maximum is over finitely many budgets, and a smaller budget can never end with fewer
/// samples or a coarser level than a larger one. Raising either lowers the predicted error,
/// so the result still meets the budget.
pub fn choose(scene: &Scene, max_error: f64, supported: &[Sampling]) -> Choice {
    choose_with(scene, max_error, supported, &Calibration::default())
}

/// [`choose`], with the OBJ objects' shares as `calibration` measured them (where it measured
/// them for `supported`) instead of as the model predicts.
pub fn choose_with(scene: &Scene, max_error: f64, supported: &[Sampling], calibration: &Calibration) -> Choice {
    let setup = Setup::new(scene, supported, calibration);
    let (k0, levels0, first) = setup.cheapest(max_error);
    let (mut k, mut levels) = (k0, levels0.clone());
    for b in setup.breakpoints().into_iter().filter(|&b| b > max_error) {
        let (bk, blevels, _) = setup.cheapest(b);
        k = k.max(bk);
        for (l, bl) in levels.iter_mut().zip(blevels) {
            *l = (*l).max(bl);
        }
    }
    if (k, &levels) == (k0, &levels0) {
        return first;
    }
    setup.evaluate(max_error, k, &levels, first.reachable)
}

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
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shading::Preset;

    fn canonical(preset: Preset) -> Scene {
        let mut s = Scene::lecture_sphere(8).unwrap();
        s.set_preset(preset);
        s.set_silhouettes(None);
        s
    }

    /// (samples, every object's level as an ordered fineness) of `c`.
    /// (samples, shaded per sample), and every object's (stacks, level of detail).
    type Fineness = ((u32, bool), Vec<(u32, u32)>);

    fn fineness(c: &Choice) -> Fineness {
        let levels = c
            .objects
            .iter()
            .map(|o| {
                let lod = o.lod.map_or(u32::MAX, |e| (1.0 / e) as u32);
                (o.tessellation.unwrap_or(0), lod)
            })
            .collect();
        ((c.samples, c.per_sample), levels)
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
                assert!(
                    now.0 >= last.0,
                    "{name}: budget {e} chose fewer samples: {now:?} after {last:?}"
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
