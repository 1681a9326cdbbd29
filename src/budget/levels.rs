//! What the error budget chooses among for one object: its levels (stacks, levels of detail or
//! its own mesh), each with its predicted share of the image's error, and how the object lands
//! in the image (projected radius, silhouette length, contrast).

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use glam::DVec3;

use super::{lod_models, ModeModel, Sampling, View, LOD_ERRORS, TESSELLATIONS};
use crate::mesh::Mesh;
use crate::metrics::EIGHT_BIT_FLOOR;
use crate::scene::{MeshSource, Object, Scene};
use crate::shading::Preset;

/// An object's projected radius in pixels: its world bounding sphere (posed, where it is
/// skinned) seen from the camera.
pub fn projected_radius(scene: &Scene, object: &Object) -> f64 {
    let (middle, reach) = bounding_sphere(&object.posed_mesh());
    let centre = object.transform.transform_point3(middle);
    let scale = [DVec3::X, DVec3::Y, DVec3::Z]
        .iter()
        .map(|&a| object.transform.transform_vector3(a).length())
        .fold(0.0f64, f64::max);
    let radius = reach * scale;
    let distance = (centre - scene.camera.eye).length();
    if let Some(h) = scene.camera.ortho {
        return 0.5 * scene.size.1 as f64 * radius / h;
    }
    let half_fov = (scene.camera.fov_y_deg.to_radians() * 0.5).tan();
    if distance <= radius {
        return scene.size.1 as f64; // the eye is inside: the object fills the view
    }
    let angular = (radius / distance).asin();
    0.5 * scene.size.1 as f64 * angular.tan() / half_fov
}

/// The centre of a mesh's bounds and the farthest vertex from it (object space).
pub fn bounding_sphere(mesh: &Mesh) -> (DVec3, f64) {
    let (lo, hi) = mesh.bounds();
    let middle = (lo + hi) * 0.5;
    let reach = (0..mesh.positions.len())
        .map(|i| (mesh.position(i) - middle).length())
        .fold(0.0f64, f64::max);
    (middle, reach)
}

pub(super) fn triangles(source: &MeshSource, n: u32) -> f64 {
    match source {
        MeshSource::Torus { .. } => 4.0 * n as f64 * n as f64,
        _ => 4.0 * n as f64 * (n as f64 - 1.0),
    }
}

/// One thing the chooser may pick for an object, coarsest first in [`Options::levels`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Level {
    pub tessellation: Option<u32>,
    pub lod: Option<f32>,
    pub triangles: f64,
}

/// An object's levels and, per level and sample count, its predicted share of the image's
/// MSE.
pub(super) struct Options {
    pub radius_px: f64,
    pub outline_scale: f64,
    pub levels: Vec<Level>,
    /// `share[level][k]`: at the `k`-th supported sample count.
    pub share: Vec<Vec<f64>>,
    /// The thumbnail the shares were measured on, if they were ([`super::calibrate`]).
    pub measured_on: Option<(u32, u32)>,
}

/// Triangles of a level of detail at `e`, estimated as `k / e` (capped at the full mesh),
/// with `k` from one simplification of the mesh at 1/1024 (one of [`LOD_ERRORS`], taken from
/// `lods`, which the thumbnails that measure the levels share).
fn lod_triangle_constant(mesh: &Arc<Mesh>, lods: &LodCache) -> f64 {
    let anchor = 1.0 / 1024.0;
    lods.simplified(mesh, anchor).triangle_count() as f64 * anchor as f64
}

/// The projected length, in pixels, of the silhouette edges of `o`'s mesh seen from the
/// camera of `scene` ((e·n0)(e·n1) ≤ 0, boundaries included; hidden ones too, so it errs
/// long): where a mesh's image has edges to alias, which for anything but a convex solid is
/// more than its bounding circle.
pub fn silhouette_px(scene: &Scene, o: &Object) -> f64 {
    let (w, h) = scene.size;
    let vp = scene.camera.view_projection(w as f64 / h as f64);
    let eye = o.transform.inverse() * scene.camera.eye_vector(false);
    let screen = |p: DVec3| -> Option<glam::DVec2> {
        let c = vp * (o.transform.transform_point3(p) - scene.camera.eye).extend(1.0);
        (c.w > 1e-9).then(|| glam::DVec2::new((c.x / c.w + 1.0) * 0.5 * w as f64, (c.y / c.w + 1.0) * 0.5 * h as f64))
    };
    crate::mesh::edges(&o.mesh)
        .iter()
        .filter(|e| e.is_silhouette(eye))
        .filter_map(|e| Some((screen(e.a)? - screen(e.b)?).length()))
        .sum()
}

/// How much the colour differences of `o`'s image weigh against those the models were fitted
/// on (the lecture's material on black): Σ(c_r − background)² over the channels against
/// Σ c_lecture². Edges alias, and levels of detail err, in proportion to the colours they
/// separate.
pub(super) fn contrast(o: &Object, background: [f32; 3]) -> f64 {
    let lecture = crate::scene::Material::default().color;
    let sq = |c: [f32; 3], bg: [f32; 3]| (0..3).map(|i| (c[i] as f64 - bg[i] as f64).powi(2)).sum::<f64>();
    (sq(o.material.color, background) / sq(lecture, [0.0; 3])).max(1e-3)
}

/// The levels of `o` seen in `view` and their shares at each of `samples`. `outline_scale`
/// is its silhouette's length against the circle of its projected radius (1 for the
/// procedural solids, whose model was fitted with their own outline). The model knows
/// nothing of shading per sample: there it predicts the count's error shaded once per pixel,
/// so only a measured object ([`super::calibrate`]) gains from it.
pub(super) fn options(
    o: &Object,
    m: &ModeModel,
    view: View,
    (samples, outline_scale): (&[Sampling], f64),
    lods: &LodCache,
) -> Options {
    let floor2 = EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR;
    let above = |rmse: f64| (rmse * rmse - floor2).max(0.0);
    let full = o.mesh.triangle_count() as f64;
    let (levels, share): (Vec<Level>, Vec<Vec<f64>>) = match &o.source {
        MeshSource::Sphere { .. } | MeshSource::Torus { .. } => TESSELLATIONS
            .iter()
            .map(|&n| {
                let level = Level {
                    tessellation: Some(n),
                    lod: None,
                    triangles: triangles(&o.source, n),
                };
                (
                    level,
                    samples.iter().map(|s| above(m.predict(n, s.samples, view))).collect(),
                )
            })
            .unzip(),
        MeshSource::File(_) => {
            let posed = o.posed_mesh();
            let (lo, hi) = posed.bounds();
            let extent = (hi - lo).max_element();
            let (_, reach) = bounding_sphere(&posed);
            let k = lod_triangle_constant(&o.mesh, lods);
            let lod_model = lod_models().iter().find(|l| l.mode == m.mode);
            // A level's share, at relative error `rel` (ε·D/ρ; 0 for the full mesh): the
            // calibrated model, or where a mode has none, the sphere whose chord sag is the same
            // fraction of its radius.
            let share_at = |rel: f64, s: u32| match lod_model {
                Some(l) => l.share(m, rel, s, view, outline_scale),
                None => {
                    let stacks = if rel > 0.0 {
                        std::f64::consts::PI / (2.0 * (1.0 - rel.min(1.0)).acos().max(1e-9))
                    } else {
                        f64::INFINITY
                    };
                    above(m.predict_surface(stacks, rel * view.radius_px, s, view, outline_scale))
                }
            };
            let mut levels: Vec<(Level, Vec<f64>)> = LOD_ERRORS
                .iter()
                .map(|&e| {
                    let rel = e as f64 * extent / reach.max(1e-30);
                    let level = Level {
                        tessellation: None,
                        lod: Some(e),
                        triangles: (k / e as f64).min(full),
                    };
                    (level, samples.iter().map(|s| share_at(rel, s.samples)).collect())
                })
                .collect();
            levels.push((
                Level {
                    tessellation: None,
                    lod: None,
                    triangles: full,
                },
                samples.iter().map(|s| share_at(0.0, s.samples)).collect(),
            ));
            levels.into_iter().unzip()
        }
        // The cube and the plane are exact: only their outline's aliasing counts.
        _ => (
            vec![Level {
                tessellation: None,
                lod: None,
                triangles: full,
            }],
            vec![samples
                .iter()
                .map(|s| above(m.predict_surface(f64::INFINITY, 0.0, s.samples, view, outline_scale)))
                .collect()],
        ),
    };
    Options {
        radius_px: view.radius_px,
        outline_scale,
        levels,
        share,
        measured_on: None,
    }
}

/// How many simplified meshes a [`LodCache`] keeps: a few levels of a few meshes.
pub const LOD_CACHE_ENTRIES: usize = 32;

/// Simplified meshes, each kept beside the mesh it was made from: a renderer's (every budget
/// it applies and every thumbnail it measures share it), bounded to [`LOD_CACHE_ENTRIES`],
/// the oldest going first. A hit needs the very source mesh or one equal to it, never just
/// an equal fingerprint.
#[derive(Default)]
pub struct LodCache {
    /// Oldest first.
    entries: Mutex<VecDeque<LodEntry>>,
}

/// (the source's fingerprint, the level's bits, the source, the source simplified).
type LodEntry = (u64, u32, Arc<Mesh>, Arc<Mesh>);

impl std::fmt::Debug for LodCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.entries.lock().map_or(0, |e| e.len());
        write!(f, "LodCache({n} meshes)")
    }
}

impl LodCache {
    /// `mesh` simplified to within `e` of its extent, from the cache where it holds it.
    pub fn simplified(&self, mesh: &Arc<Mesh>, e: f32) -> Arc<Mesh> {
        let key = (mesh.fingerprint(), e.to_bits());
        let same = |source: &Arc<Mesh>| Arc::ptr_eq(source, mesh) || **source == **mesh;
        if let Ok(entries) = self.entries.lock() {
            if let Some((.., lod)) = (entries.iter()).find(|(f, l, source, _)| (*f, *l) == key && same(source)) {
                return lod.clone();
            }
        }
        let lod = Arc::new(mesh.simplified(e).0);
        if let Ok(mut entries) = self.entries.lock() {
            if entries.len() >= LOD_CACHE_ENTRIES {
                entries.pop_front();
            }
            entries.push_back((key.0, key.1, mesh.clone(), lod.clone()));
        }
        lod
    }

    /// How many simplified meshes it holds.
    pub fn len(&self) -> usize {
        self.entries.lock().map_or(0, |e| e.len())
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The preset whose fitted model stands for `o`'s shading.
pub(super) fn nearest_preset(o: &Object) -> Preset {
    use crate::shading::{Interpolation, Model};
    let s = o.shading;
    if s.textured {
        return Preset::Textured;
    }
    match (s.interpolation, s.model) {
        (Interpolation::Face, _) => Preset::Flat,
        (Interpolation::Vertex, _) => Preset::Gouraud,
        (_, Model::Phong) | (_, Model::Lecture) => Preset::Phong,
        (_, Model::BlinnPhong) | (_, Model::Lambert) | (_, Model::Unlit) => Preset::BlinnPhong,
        (_, Model::Gooch) => Preset::Gooch,
    }
}
