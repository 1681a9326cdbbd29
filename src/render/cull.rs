//! Back-face culling where it cannot change the image.
//!
//! A closed, consistently wound mesh (see [`crate::mesh::Closure`]) seen from outside shows
//! only the faces turned toward the eye: along any ray from outside, the first surface met is
//! one being entered. So its other faces can be culled — unless the eye is inside, or the
//! near plane cuts the mesh open; either way a viewer could then see faces turned away. The
//! test for that is conservative: the world-space bounds of the object must lie farther from
//! the eye than any point of the near-plane rectangle.
//!
//! Which side is culled follows the winding seen on screen: counter-clockwise is front, a
//! mesh wound inside out has its clockwise faces outward, and a transform with a negative
//! determinant (a mirror) swaps the two again.

use ash::vk;
use glam::{DMat3, DVec3};

use crate::mesh::Closure;
use crate::scene::{Camera, Object};

/// Which faces a mesh draw skips.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Cull {
    /// Both sides drawn.
    #[default]
    None,
    /// Faces clockwise on screen skipped.
    Back,
    /// Faces counter-clockwise on screen skipped (inside-out or mirrored closed meshes).
    Front,
}

impl Cull {
    /// The Vulkan cull mode (front faces are counter-clockwise).
    pub(crate) fn flags(self) -> vk::CullModeFlags {
        match self {
            Cull::None => vk::CullModeFlags::NONE,
            Cull::Back => vk::CullModeFlags::BACK,
            Cull::Front => vk::CullModeFlags::FRONT,
        }
    }
}

/// The choice for one object, with the reason `--explain` prints. Made per object per frame,
/// so it allocates nothing: the reason is data, put into words by `Display`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CullChoice {
    /// What is culled.
    pub cull: Cull,
    /// Why.
    pub reason: CullReason,
    /// Whether the object's transform mirrors it (a negative determinant), which swapped the
    /// side culled.
    pub mirrored: bool,
}

/// Why a [`CullChoice`] was made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CullReason {
    /// The scene's `double_sided` key, with its value.
    DoubleSided(bool),
    /// No analysis of the mesh was at hand.
    NotAnalysed,
    /// What the mesh's topology allows (culled when closed), as analysed.
    Topology(Closure),
    /// Closed, as the mesh's builder claims (the procedural solids; not analysed again).
    Built(Closure),
    /// Closed, but the eye or the near plane reaches the mesh's bounds.
    EyeReaches(Closure),
    /// Blended: its back faces show through its front ones.
    Translucent,
    /// Skinned or morphed: a pose may fold its surface, so that back faces show.
    Deformed,
}

impl std::fmt::Display for CullChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.reason {
            CullReason::DoubleSided(v) => write!(f, "double_sided = {v}")?,
            CullReason::NotAnalysed => write!(f, "mesh not analysed")?,
            CullReason::Topology(c) => write!(f, "{c}")?,
            CullReason::Built(c) => write!(f, "{c}, by construction")?,
            CullReason::EyeReaches(c) => write!(f, "{c}, but the eye or near plane reaches its bounds")?,
            CullReason::Translucent => write!(f, "blended: its back faces show through")?,
            CullReason::Deformed => write!(f, "skinned or morphed: a pose may fold it, showing back faces")?,
        }
        if self.mirrored && self.cull != Cull::None {
            write!(f, ", mirrored (negative determinant)")?;
        }
        Ok(())
    }
}

/// What prepare learns once per mesh, so a frame's choice costs a few multiplications.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MeshFacts {
    pub closure: Closure,
    /// Whether `closure` is the mesh builder's claim rather than an analysis.
    pub claimed: bool,
    /// Object-space bounds of the positions triangles use.
    pub bounds: (DVec3, DVec3),
}

impl MeshFacts {
    /// The facts of `mesh`, its closure analysed from `adjacency` (made here when needed and
    /// not given) unless its builder's claim still holds.
    pub fn of(mesh: &crate::mesh::Mesh, adjacency: Option<&crate::mesh::Adjacency>) -> MeshFacts {
        let claim = mesh.known_closure.and_then(|k| k.of(mesh));
        let analysed = || match adjacency {
            Some(a) => crate::mesh::closure_of(mesh, a),
            None => crate::mesh::closure(mesh),
        };
        MeshFacts {
            closure: claim.unwrap_or_else(analysed),
            claimed: claim.is_some(),
            bounds: mesh.bounds(),
        }
    }
}

/// Whether any point of `object`'s world bounds is within reach of the near-plane rectangle
/// of `camera` (or the eye is inside them).
fn near_plane_reaches(object: &Object, bounds: (DVec3, DVec3), camera: &Camera, aspect: f64) -> bool {
    let (lo, hi) = bounds;
    let (mut wlo, mut whi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for corner in crate::mesh::box_corners(lo, hi) {
        let w = object.transform.transform_point3(corner);
        wlo = wlo.min(w);
        whi = whi.max(w);
    }
    let nearest = camera.eye.clamp(wlo, whi);
    let (hw, hh) = camera.half_extents_at(camera.near, aspect);
    // The farthest a near-plane point lies from the eye, with a margin for rounding.
    let reach = (camera.near.powi(2) + hw * hw + hh * hh).sqrt() * 1.01 + 1e-9 * camera.eye.length();
    (nearest - camera.eye).length() <= reach
}

/// What to cull for `object` seen by `camera` (output aspect `aspect`), and why.
pub(crate) fn choose(object: &Object, facts: Option<&MeshFacts>, camera: &Camera, aspect: f64) -> CullChoice {
    let mirrored = DMat3::from_mat4(object.transform).determinant() < 0.0;
    let none = |reason| CullChoice {
        cull: Cull::None,
        reason,
        mirrored,
    };
    let side = |outward: bool, reason| CullChoice {
        // Counter-clockwise outward and unmirrored: the clockwise (back) faces are hidden.
        cull: if outward != mirrored { Cull::Back } else { Cull::Front },
        reason,
        mirrored,
    };
    match (object.double_sided, facts) {
        (Some(true), _) => none(CullReason::DoubleSided(true)),
        (Some(false), f) => {
            let outward = !matches!(f.map(|f| f.closure), Some(Closure::Closed { outward: false }));
            side(outward, CullReason::DoubleSided(false))
        }
        (None, _) if object.material.blend.is_some() => none(CullReason::Translucent),
        (None, _) if object.deformed() => none(CullReason::Deformed),
        (None, None) => none(CullReason::NotAnalysed),
        (None, Some(f)) => match f.closure {
            Closure::Closed { outward } => {
                if near_plane_reaches(object, f.bounds, camera, aspect) {
                    none(CullReason::EyeReaches(f.closure))
                } else {
                    let why = if f.claimed {
                        CullReason::Built
                    } else {
                        CullReason::Topology
                    };
                    side(outward, why(f.closure))
                }
            }
            other => none(CullReason::Topology(other)),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scene;

    #[test]
    fn the_canonical_sphere_is_culled_and_an_eye_inside_it_is_not() {
        let mut s = Scene::lecture_sphere(8).unwrap();
        let facts = MeshFacts::of(&s.objects[0].mesh, None);
        let pick = |s: &Scene| choose(&s.objects[0], Some(&facts), &s.camera, 1.0).cull;
        assert_eq!(pick(&s), Cull::Back);
        s.objects[0].transform = glam::DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0));
        assert_eq!(pick(&s), Cull::Front, "a mirror swaps the sides");
        s.objects[0].transform = glam::DMat4::IDENTITY;
        s.camera.eye = DVec3::new(0.0, 0.0, 0.5);
        assert_eq!(pick(&s), Cull::None, "eye inside");
        // The near plane's corners reach past 1.0 from an eye 1.05 away.
        s.camera.eye = DVec3::new(0.0, 0.0, 1.05);
        s.camera.near = 0.1;
        assert_eq!(pick(&s), Cull::None, "near plane cuts it");
        s.camera.near = 0.01;
        assert_eq!(pick(&s), Cull::Back);
        s.objects[0].double_sided = Some(true);
        assert_eq!(pick(&s), Cull::None);
    }
}
