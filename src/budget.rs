//! An error budget: the cheapest tessellation and sample count whose predicted image error
//! (RMSE against the exact surface, [`crate::bench::ErrorModel`]) is within a given E.
//!
//! The model is fitted, when first needed, to the bench run committed in
//! `docs/bench/bench.csv` (embedded at build time), so the choice and
//! `docs/bench/error-model.md` always rest on the same constants. What it covers: the
//! procedural sphere and torus (their stacks or segments are chosen per object) and the MSAA
//! sample count (one per image, among those the device offers). Other meshes keep their
//! triangles; their outline still counts toward the image's error and the sample count.
//!
//! Cost is predicted as pixels × samples plus triangles, with the two weights fitted to the
//! same bench run: only the order of the candidates matters.

use std::sync::OnceLock;

use glam::DVec3;

use crate::bench::{BenchRow, ErrorModel, ModeModel, View};
use crate::scene::{MeshSource, Object, Scene};

/// The stacks (or torus segments) a budget chooses from.
pub const TESSELLATIONS: [u32; 13] = [4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256];

/// The budget `--tessellation auto` uses: at 512² one sample reaches it from 64 stacks on,
/// where every mode's error stops falling (see docs/bench/).
pub const DEFAULT_MAX_ERROR: f64 = 0.006;

fn committed_rows() -> &'static [BenchRow] {
    static ROWS: OnceLock<Vec<BenchRow>> = OnceLock::new();
    ROWS.get_or_init(|| {
        let text = include_str!("../docs/bench/bench.csv");
        csv::Reader::from_reader(text.as_bytes())
            .deserialize()
            .filter_map(|r| r.ok())
            .collect()
    })
}

/// The error model fitted to the committed bench run.
pub fn model() -> &'static ErrorModel {
    static MODEL: OnceLock<ErrorModel> = OnceLock::new();
    MODEL.get_or_init(|| ErrorModel::fit(committed_rows()))
}

/// What the budget chose for one object.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectChoice {
    /// Object index in the scene.
    pub object: usize,
    /// The stacks (sphere) or segments (torus) chosen; `None` for a mesh that keeps its own.
    pub tessellation: Option<u32>,
    /// Its predicted share of the image's mean squared error.
    pub predicted_mse: f64,
    /// Its projected radius, pixels.
    pub radius_px: f64,
}

/// What a budget chose for a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// The budget asked for.
    pub max_error: f64,
    /// Samples per pixel.
    pub samples: u32,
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
            "error budget {}: {} sample(s), predicted RMSE {:.5}{}",
            self.max_error,
            self.samples,
            self.predicted,
            if self.reachable {
                String::new()
            } else {
                " — the budget is below what this device can reach; rendering the best it can".into()
            }
        )?;
        for o in &self.objects {
            match o.tessellation {
                Some(n) => writeln!(
                    f,
                    "  object {}: {n} stacks (projected radius {:.0} px, predicted share of MSE {:.2e})",
                    o.object + 1,
                    o.radius_px,
                    o.predicted_mse
                )?,
                None => writeln!(
                    f,
                    "  object {}: its own mesh (projected radius {:.0} px)",
                    o.object + 1,
                    o.radius_px
                )?,
            }
        }
        Ok(())
    }
}

/// An object's projected radius in pixels: its world bounding sphere seen from the camera.
pub fn projected_radius(scene: &Scene, object: &Object) -> f64 {
    let (lo, hi) = object.mesh.bounds();
    let middle = (lo + hi) * 0.5;
    let reach = (0..object.mesh.positions.len())
        .map(|i| (object.mesh.position(i) - middle).length())
        .fold(0.0f64, f64::max);
    let centre = object.transform.transform_point3(middle);
    let scale = [DVec3::X, DVec3::Y, DVec3::Z]
        .iter()
        .map(|&a| object.transform.transform_vector3(a).length())
        .fold(0.0f64, f64::max);
    let radius = reach * scale;
    let distance = (centre - scene.camera.eye).length();
    let half_fov = (scene.camera.fov_y_deg.to_radians() * 0.5).tan();
    if distance <= radius {
        return scene.size.1 as f64; // the eye is inside: the object fills the view
    }
    let angular = (radius / distance).asin();
    0.5 * scene.size.1 as f64 * angular.tan() / half_fov
}

/// Cost weights (ms per megapixel-sample, ms per million triangles) fitted to the bench.
fn cost_weights() -> (f64, f64) {
    static W: OnceLock<(f64, f64)> = OnceLock::new();
    *W.get_or_init(|| {
        // Least squares of median_ms = a·(pixels·samples/1e6) + b·(triangles/1e6) over the
        // committed rows.
        let rows: Vec<(f64, f64, f64)> = committed_rows()
            .iter()
            .filter(|r| r.stacks > 0 && r.median_ms.is_finite())
            .map(|r| {
                let px = r.width as f64 * r.height as f64 * r.samples as f64 / 1e6;
                (px, r.triangles as f64 / 1e6, r.median_ms)
            })
            .collect();
        let (mut sxx, mut sxy, mut syy, mut sxt, mut syt) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(x, y, t) in &rows {
            sxx += x * x;
            sxy += x * y;
            syy += y * y;
            sxt += x * t;
            syt += y * t;
        }
        let det = sxx * syy - sxy * sxy;
        if det.abs() < 1e-12 {
            return (10.0, 80.0);
        }
        let a = (sxt * syy - syt * sxy) / det;
        let b = (syt * sxx - sxt * sxy) / det;
        (a.max(1e-3), b.max(1e-3))
    })
}

fn triangles(source: &MeshSource, n: u32) -> f64 {
    match source {
        MeshSource::Torus { .. } => 4.0 * n as f64 * n as f64,
        _ => 4.0 * n as f64 * (n as f64 - 1.0),
    }
}

/// The cheapest configuration of `scene` whose predicted RMSE is within `max_error`, with
/// the sample count among `supported` (ascending). Where none is, the best reachable.
pub fn choose(scene: &Scene, max_error: f64, supported: &[u32]) -> Choice {
    let model = model();
    let (w, h) = scene.size;
    let floor2 = crate::bench::EIGHT_BIT_FLOOR * crate::bench::EIGHT_BIT_FLOOR;
    let (per_px, per_tri) = cost_weights();
    let fallback = model.modes.first();
    let views: Vec<(View, Option<&ModeModel>)> = scene
        .objects
        .iter()
        .map(|o| {
            let view = View {
                width: w,
                height: h,
                radius_px: projected_radius(scene, o),
            };
            (view, model.mode(preset_name(o)).or(fallback))
        })
        .collect();
    let mut best: Option<Choice> = None;
    let mut most_accurate: Option<Choice> = None;
    let samples: Vec<u32> = if supported.is_empty() {
        vec![1]
    } else {
        supported.to_vec()
    };
    for &s in &samples {
        let budget2 = (max_error * max_error - floor2).max(0.0);
        let area: f64 = views
            .iter()
            .map(|(v, _)| v.radius_px * v.radius_px)
            .sum::<f64>()
            .max(1e-9);
        let mut objects = Vec::new();
        let mut mse = floor2;
        let mut cost = per_px * (w as f64 * h as f64 * s as f64) / 1e6;
        let mut fine = true;
        for (k, (o, (view, m))) in scene.objects.iter().zip(&views).enumerate() {
            let Some(m) = m else { continue };
            let allowed = budget2 * view.radius_px * view.radius_px / area;
            let (pick, met) = pick_for(o, m, s, *view, allowed);
            fine &= met;
            mse += pick.predicted_mse;
            cost += per_tri * pick_triangles(o, pick.tessellation) / 1e6;
            objects.push(ObjectChoice { object: k, ..pick });
        }
        let predicted = mse.sqrt();
        let reachable = fine && predicted <= max_error * (1.0 + 1e-9);
        let c = Choice {
            max_error,
            samples: s,
            objects,
            predicted,
            cost,
            reachable,
        };
        if reachable && best.as_ref().is_none_or(|b| c.cost < b.cost) {
            best = Some(c.clone());
        }
        if most_accurate.as_ref().is_none_or(|b| c.predicted < b.predicted) {
            most_accurate = Some(c);
        }
    }
    best.or(most_accurate).unwrap_or(Choice {
        max_error,
        samples: 1,
        objects: Vec::new(),
        predicted: f64::NAN,
        cost: 0.0,
        reachable: false,
    })
}

/// An object's share of the image's MSE at `n` stacks and `s` samples: its prediction less
/// the floor, which the image has once.
fn share(m: &ModeModel, n: u32, s: u32, v: View) -> f64 {
    let floor2 = crate::bench::EIGHT_BIT_FLOOR * crate::bench::EIGHT_BIT_FLOOR;
    (m.predict(n, s, v).powi(2) - floor2).max(0.0)
}

/// The fewest stacks (segments) of `o` whose share at `s` samples is within `allowed`, and
/// whether any is; a mesh that is not procedural keeps its triangles, and only its outline's
/// aliasing counts.
fn pick_for(o: &Object, m: &ModeModel, s: u32, view: View, allowed: f64) -> (ObjectChoice, bool) {
    let tessellable = matches!(o.source, MeshSource::Sphere { .. } | MeshSource::Torus { .. });
    let choice = |tessellation, predicted_mse| ObjectChoice {
        object: 0,
        tessellation,
        predicted_mse,
        radius_px: view.radius_px,
    };
    if !tessellable {
        let (_, outline) = view_fractions(view);
        let edge = m
            .edge
            .iter()
            .filter(|e| e.0 <= s)
            .max_by_key(|e| e.0)
            .map_or(0.0, |e| e.1);
        return (
            choice(None, outline * edge * (view.radius_px / m.r0).powf(-m.edge_power)),
            true,
        );
    }
    match TESSELLATIONS
        .iter()
        .map(|&n| (n, share(m, n, s, view)))
        .find(|&(_, e)| e <= allowed)
    {
        Some((n, e)) => (choice(Some(n), e), true),
        None => {
            let n = TESSELLATIONS[TESSELLATIONS.len() - 1];
            (choice(Some(n), share(m, n, s, view)), false)
        }
    }
}

/// The triangles `o` is drawn with at tessellation `n` (its own for a mesh that keeps them).
fn pick_triangles(o: &Object, n: Option<u32>) -> f64 {
    match n {
        Some(n) => triangles(&o.source, n),
        None => o.mesh.triangle_count() as f64,
    }
}

fn view_fractions(v: View) -> (f64, f64) {
    let area = v.width as f64 * v.height as f64;
    (
        std::f64::consts::PI * v.radius_px * v.radius_px / area,
        2.0 * std::f64::consts::PI * v.radius_px / area,
    )
}

/// The preset whose fitted model stands for `o`'s shading.
fn preset_name(o: &Object) -> &'static str {
    use crate::shading::{Interpolation, Model};
    let s = o.shading;
    if s.textured {
        return "textured";
    }
    match (s.interpolation, s.model) {
        (Interpolation::Face, _) => "flat",
        (Interpolation::Vertex, _) => "gouraud",
        (_, Model::Phong) | (_, Model::Lecture) => "phong",
        (_, Model::BlinnPhong) | (_, Model::Lambert) => "blinn-phong",
        (_, Model::Gooch) => "gooch",
    }
}

/// Applies `choice` to `scene`: each chosen object's mesh rebuilt at its tessellation, and
/// the sample count.
pub fn apply(scene: &mut Scene, choice: &Choice) -> crate::Result<()> {
    for c in &choice.objects {
        let (Some(n), Some(o)) = (c.tessellation, scene.objects.get_mut(c.object)) else {
            continue;
        };
        let source = match o.source {
            MeshSource::Sphere { .. } => MeshSource::Sphere { stacks: n },
            MeshSource::Torus { .. } => MeshSource::Torus { segments: n },
            _ => continue,
        };
        if o.source != source {
            o.mesh = std::sync::Arc::new(crate::scene::build_mesh(&source)?);
            o.source = source;
        }
    }
    scene.samples = choice.samples;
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

    #[test]
    fn a_smaller_budget_never_chooses_fewer_samples_nor_less_tessellation_at_the_same_samples() {
        // Weaker than the "never less tessellation": where a smaller budget moves to
        // more samples, the cheapest choice may take fewer stacks (Gouraud at 512²: 1×64 at
        // 0.006, 4×48 at 0.004). Left open in issue 14.
        for preset in Preset::ALL {
            let s = canonical(preset);
            let mut last = (0, 0);
            for e in [0.05, 0.02, 0.01, 0.008, 0.006, 0.004, 0.003, 0.002] {
                let c = choose(&s, e, &[1, 4]);
                let now = (c.samples, c.objects[0].tessellation.unwrap_or(0));
                assert!(
                    now.0 >= last.0 && (now.0 > last.0 || now.1 >= last.1),
                    "{preset}: budget {e} chose {now:?} after {last:?}"
                );
                last = now;
            }
        }
    }

    #[test]
    fn a_budget_below_the_floor_renders_the_best_reachable_and_says_so() {
        let s = canonical(Preset::Phong);
        let c = choose(&s, 0.0001, &[1, 4]);
        assert!(!c.reachable);
        assert_eq!(c.samples, 4);
        assert_eq!(c.objects[0].tessellation, Some(256));
        assert!(c.to_string().contains("below what this device can reach"));
        let met = choose(&s, 0.006, &[1, 4]);
        assert!(met.reachable && met.predicted <= 0.006);
    }

    #[test]
    fn the_canonical_radius_is_the_benchs() {
        let s = Scene::lecture_sphere(8).unwrap();
        let r = projected_radius(&s, &s.objects[0]);
        assert!((r - crate::bench::canonical_radius_px(512)).abs() < 0.5, "{r}");
    }
}
