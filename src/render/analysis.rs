//! What preparing learns about a scene on the CPU alone ([`SceneAnalysis`]): each mesh's
//! closure and bounds for culling, and for flat shading its faces and strips. The `ashade`
//! binary computes it on a second thread while the Vulkan instance and device are created.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::cull::MeshFacts;
use super::pack::{FlatFaces, Strips};
use super::program::VertexFormat;
use super::CullPolicy;
use crate::scene::{Object, Scene};
use crate::shading::Interpolation;

/// What preparing learns about a scene's meshes on the CPU alone — whether each is closed,
/// its bounds, and for flat shading its strips — so that it can be computed while the
/// renderer is being created (the `ashade` binary does) and handed to
/// [`Renderer::prepare_analysed`].
pub struct SceneAnalysis {
    /// Per object: the mesh analysed and what was learnt (`None`: not needed).
    pub(super) objects: Vec<(Arc<crate::mesh::Mesh>, Option<MeshFacts>)>,
    /// Per distinct mesh drawn flat: its strips.
    strips: Vec<(Arc<crate::mesh::Mesh>, Arc<Strips>)>,
    /// Per distinct mesh drawn flat and kind of face value (shared or not): its faces.
    faces: Vec<(Arc<crate::mesh::Mesh>, bool, Arc<FlatFaces>)>,
    pub(super) took: Duration,
}

impl SceneAnalysis {
    /// Analyses every mesh of `scene` that `policy` may cull, and lays out the flat faces of
    /// every mesh drawn flat, with its strips where they could beat the list (each distinct
    /// mesh once).
    pub fn of(scene: &Scene, policy: CullPolicy) -> SceneAnalysis {
        let started = Instant::now();
        let mut seen: HashMap<*const crate::mesh::Mesh, MeshFacts> = HashMap::new();
        let objects = scene
            .objects
            .iter()
            .map(|o| {
                let facts = (policy == CullPolicy::Auto && o.double_sided != Some(true)).then(|| {
                    *seen
                        .entry(Arc::as_ptr(&o.mesh))
                        .or_insert_with(|| MeshFacts::of(&o.mesh))
                });
                (o.mesh.clone(), facts)
            })
            .collect();
        // Flat shading's faces and strips, per distinct mesh drawn flat (the layout is chosen
        // from them).
        let mut strips: Vec<(Arc<crate::mesh::Mesh>, Arc<Strips>)> = Vec::new();
        let mut faces: Vec<(Arc<crate::mesh::Mesh>, bool, Arc<FlatFaces>)> = Vec::new();
        for o in scene
            .objects
            .iter()
            .filter(|o| o.shading.interpolation == Interpolation::Face)
        {
            let shared = !VertexFormat::face_point(o.shading, scene.has_point_light());
            let f = match faces.iter().find(|(m, s, _)| Arc::ptr_eq(m, &o.mesh) && *s == shared) {
                Some((_, _, f)) => Arc::clone(f),
                None => {
                    let f = Arc::new(FlatFaces::new(&o.mesh, shared));
                    faces.push((o.mesh.clone(), shared, Arc::clone(&f)));
                    f
                }
            };
            if f.strips_may_win() && !strips.iter().any(|(m, _)| Arc::ptr_eq(m, &o.mesh)) {
                strips.push((o.mesh.clone(), Arc::new(Strips::new(&o.mesh))));
            }
        }
        SceneAnalysis {
            objects,
            strips,
            faces,
            took: started.elapsed(),
        }
    }

    /// The strips of `mesh`, if this analysis walked that very mesh.
    pub(super) fn strips(&self, mesh: &Arc<crate::mesh::Mesh>) -> Option<Arc<Strips>> {
        self.strips
            .iter()
            .find(|(m, _)| Arc::ptr_eq(m, mesh))
            .map(|(_, s)| Arc::clone(s))
    }

    /// The flat faces of `mesh` (`shared` as [`FlatFaces::new`] takes it), if this analysis
    /// made them for that very mesh.
    pub(super) fn faces(&self, mesh: &Arc<crate::mesh::Mesh>, shared: bool) -> Option<Arc<FlatFaces>> {
        self.faces
            .iter()
            .find(|(m, s, _)| Arc::ptr_eq(m, mesh) && *s == shared)
            .map(|(_, _, f)| Arc::clone(f))
    }

    /// How long the analysis took.
    pub fn took(&self) -> Duration {
        self.took
    }

    /// Object `k`'s facts, if it was analysed with this very mesh; else analysed now.
    pub(crate) fn facts(&self, k: usize, object: &Object, policy: CullPolicy) -> Option<MeshFacts> {
        if policy == CullPolicy::Off || object.double_sided == Some(true) {
            return None;
        }
        match self.objects.get(k) {
            Some((mesh, Some(f))) if Arc::ptr_eq(mesh, &object.mesh) => Some(*f),
            _ => Some(MeshFacts::of(&object.mesh)),
        }
    }
}
