//! What preparing learns about a scene on the CPU alone ([`SceneAnalysis`]): each mesh's
//! closure and bounds for culling, and its silhouette edges, both from one adjacency per mesh.
//! The `ashade` binary computes it on a second thread while the Vulkan instance and device are
//! created.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::cull::MeshFacts;
use crate::mesh::{Adjacency, Edge, Mesh};
use crate::scene::{Object, Scene};

/// What preparing learns about a scene's meshes on the CPU alone — whether each is closed,
/// its bounds, its silhouette edges — so that it can be computed while the
/// renderer is being created (the `ashade` binary does) and handed to
/// [`crate::Renderer::plan_analysed`].
pub struct SceneAnalysis {
    /// Per object: the mesh analysed and what was learnt (`None`: not needed).
    pub(super) objects: Vec<(Arc<Mesh>, Option<MeshFacts>)>,
    /// Per distinct mesh drawn with silhouettes: its edges.
    edges: Vec<(Arc<Mesh>, Arc<Vec<Edge>>)>,
    pub(super) took: Duration,
}

impl SceneAnalysis {
    /// Analyses every mesh of `scene` that may be culled or has silhouettes, each distinct
    /// mesh once, from one adjacency.
    pub fn of(scene: &Scene) -> SceneAnalysis {
        let started = Instant::now();
        /// Per distinct mesh: its facts and its silhouette edges, once found.
        type Learnt = (Option<MeshFacts>, Option<Arc<Vec<Edge>>>);
        let mut seen: HashMap<*const Mesh, Learnt> = HashMap::new();
        let mut objects = Vec::with_capacity(scene.objects.len());
        let mut edges = Vec::new();
        for o in &scene.objects {
            let (cull, outline) = (o.double_sided != Some(true), o.silhouettes.is_some());
            let entry = seen.entry(Arc::as_ptr(&o.mesh)).or_default();
            let claimed = o.mesh.known_closure.is_some_and(|k| k.of(&o.mesh).is_some());
            let needs_adjacency = (cull && entry.0.is_none() && !claimed) || (outline && entry.1.is_none());
            let adjacency = needs_adjacency.then(|| Adjacency::of(&o.mesh));
            if cull && entry.0.is_none() {
                entry.0 = Some(MeshFacts::of(&o.mesh, adjacency.as_ref()));
            }
            if let (true, None, Some(a)) = (outline, &entry.1, &adjacency) {
                let e = Arc::new(a.silhouette_edges(&o.mesh));
                edges.push((o.mesh.clone(), e.clone()));
                entry.1 = Some(e);
            }
            objects.push((o.mesh.clone(), if cull { entry.0 } else { None }));
        }
        SceneAnalysis {
            objects,
            edges,
            took: started.elapsed(),
        }
    }

    /// The silhouette edges of `mesh`, if this analysis found them for that very mesh.
    pub(super) fn edges(&self, mesh: &Arc<Mesh>) -> Option<Arc<Vec<Edge>>> {
        self.edges
            .iter()
            .find(|(m, _)| Arc::ptr_eq(m, mesh))
            .map(|(_, e)| e.clone())
    }

    /// How long the analysis took.
    pub fn took(&self) -> Duration {
        self.took
    }

    /// Object `k`'s facts, if it was analysed with this very mesh; else analysed now.
    pub(crate) fn facts(&self, k: usize, object: &Object) -> Option<MeshFacts> {
        if object.double_sided == Some(true) {
            return None;
        }
        match self.objects.get(k) {
            Some((mesh, Some(f))) if Arc::ptr_eq(mesh, &object.mesh) => Some(*f),
            _ => Some(MeshFacts::of(&object.mesh, None)),
        }
    }
}
