//! What preparing learns about a scene on the CPU alone ([`SceneAnalysis`]): each mesh's
//! closure and bounds for culling. The `ashade`
//! binary computes it on a second thread while the Vulkan instance and device are created.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::cull::MeshFacts;
use crate::scene::{Object, Scene};

/// What preparing learns about a scene's meshes on the CPU alone — whether each is closed,
/// and its bounds — so that it can be computed while the
/// renderer is being created (the `ashade` binary does) and handed to
/// [`Renderer::prepare_analysed`].
pub struct SceneAnalysis {
    /// Per object: the mesh analysed and what was learnt (`None`: not needed).
    pub(super) objects: Vec<(Arc<crate::mesh::Mesh>, Option<MeshFacts>)>,
    pub(super) took: Duration,
}

impl SceneAnalysis {
    /// Analyses every mesh of `scene` that may be culled (each distinct mesh once).
    pub fn of(scene: &Scene) -> SceneAnalysis {
        let started = Instant::now();
        let mut seen: HashMap<*const crate::mesh::Mesh, MeshFacts> = HashMap::new();
        let objects = scene
            .objects
            .iter()
            .map(|o| {
                let facts = (o.double_sided != Some(true)).then(|| {
                    *seen
                        .entry(Arc::as_ptr(&o.mesh))
                        .or_insert_with(|| MeshFacts::of(&o.mesh))
                });
                (o.mesh.clone(), facts)
            })
            .collect();
        SceneAnalysis {
            objects,
            took: started.elapsed(),
        }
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
            _ => Some(MeshFacts::of(&object.mesh)),
        }
    }
}
