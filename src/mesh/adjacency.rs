//! Edge adjacency, built once per mesh: what the closure analysis (back-face culling) and the
//! silhouette edges both read.
//!
//! Vertices are welded by exact position (+0.0 and −0.0 as one), so texture seams and the
//! duplicated pole and seam vertices of the procedural solids do not open a surface.
//! Degenerate triangles (no normal) are left out: they cover no pixel and have no facing, so
//! they neither close nor open anything, nor make an edge a silhouette.
//!
//! An edge is a silhouette for an eye at `eye` when (e·n0)(e·n1) ≤ 0, e being the vector from
//! the edge's midpoint to the eye and n0, n1 the normals of its two faces. A boundary edge
//! (one face) is always drawn. An edge shared by more than two faces (non-manifold) is
//! recorded once per extra face, paired with the first.

use glam::DVec3;
use rustc_hash::FxHashMap;

use super::Mesh;

/// One triangle's traversal of a welded edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Traversal {
    /// The edge: its two welded vertex ids, lower first, packed as `lo << 32 | hi`.
    pub key: u64,
    /// Whether the triangle runs from the lower id to the higher.
    pub forward: bool,
    /// The triangle, as its index in the mesh.
    pub triangle: u32,
    /// The triangle's corners at the lower and the higher end (vertex indices).
    pub ends: [u32; 2],
}

/// A mesh's welded edges and the triangles that traverse them.
pub struct Adjacency {
    /// Per vertex, its welded id (dense, in order of first appearance).
    pub weld: Vec<u32>,
    /// How many welded ids there are.
    pub welded: usize,
    /// The triangles with a normal, as their indices in the mesh.
    pub triangles: Vec<u32>,
    /// Every traversal, sorted by edge: an edge's traversals are consecutive.
    traversals: Vec<Traversal>,
}

impl Adjacency {
    /// The adjacency of `mesh` (see the module docs).
    pub fn of(mesh: &Mesh) -> Adjacency {
        let mut ids: FxHashMap<[u32; 3], u32> = FxHashMap::default();
        ids.reserve(mesh.positions.len());
        let weld: Vec<u32> = mesh
            .positions
            .iter()
            .map(|p| {
                let next = ids.len() as u32;
                *ids.entry(p.map(|c| (c + 0.0).to_bits())).or_insert(next)
            })
            .collect();
        let triangles: Vec<u32> = (0..mesh.triangle_count())
            .filter(|&t| mesh.face_normal(t).is_some())
            .map(|t| t as u32)
            .collect();
        // Bucketed by the edge's lower id (a counting sort), then each short bucket sorted:
        // linear in the triangles, where one sort of every traversal was not.
        let welded = ids.len();
        let traversal = |t: u32, k: usize| {
            let tri = mesh.triangle(t as usize);
            let (i, j) = (tri[k] as u32, tri[(k + 1) % 3] as u32);
            let (a, b) = (weld[i as usize], weld[j as usize]);
            let forward = a < b;
            let (lo, hi) = if forward { (a, b) } else { (b, a) };
            Traversal {
                key: (lo as u64) << 32 | hi as u64,
                forward,
                triangle: t,
                ends: if forward { [i, j] } else { [j, i] },
            }
        };
        let mut start = vec![0usize; welded + 1];
        for &t in &triangles {
            for k in 0..3 {
                start[(traversal(t, k).key >> 32) as usize + 1] += 1;
            }
        }
        for v in 0..welded {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut traversals = vec![
            Traversal {
                key: 0,
                forward: false,
                triangle: 0,
                ends: [0; 2],
            };
            3 * triangles.len()
        ];
        for &t in &triangles {
            for k in 0..3 {
                let tr = traversal(t, k);
                let row = &mut fill[(tr.key >> 32) as usize];
                traversals[*row] = tr;
                *row += 1;
            }
        }
        for v in 0..welded {
            traversals[start[v]..start[v + 1]].sort_unstable();
        }
        Adjacency {
            weld,
            welded,
            triangles,
            traversals,
        }
    }

    /// The traversals of each welded edge, edge by edge.
    pub fn edges(&self) -> impl Iterator<Item = &[Traversal]> {
        self.traversals.chunk_by(|a, b| a.key == b.key)
    }

    /// The silhouette candidates: one [`Edge`] per welded edge with one face, and one per face
    /// beyond the first of any other.
    pub fn silhouette_edges(&self, mesh: &Mesh) -> Vec<Edge> {
        let normal = |t: &Traversal| mesh.face_normal(t.triangle as usize).unwrap_or(DVec3::Z);
        let mut out = Vec::with_capacity(self.traversals.len() / 2);
        for run in self.edges() {
            let first = &run[0];
            let (a, b) = (
                mesh.position(first.ends[0] as usize),
                mesh.position(first.ends[1] as usize),
            );
            let n0 = normal(first);
            if run.len() == 1 {
                out.push(Edge { a, b, n0, n1: None });
            }
            out.extend(run[1..].iter().map(|t| Edge {
                a,
                b,
                n0,
                n1: Some(normal(t)),
            }));
        }
        out
    }
}

/// One edge with the normals of the faces on either side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edge {
    /// First endpoint (object space).
    pub a: DVec3,
    /// Second endpoint.
    pub b: DVec3,
    /// Unit normal of one adjacent face.
    pub n0: DVec3,
    /// Unit normal of the other, or `None` for a boundary edge.
    pub n1: Option<DVec3>,
}

impl Edge {
    /// Whether the edge is drawn for `eye` (same space as the edge, homogeneous as
    /// [`crate::scene::Camera::eye_vector`]: a point with w = 1, a direction with w = 0).
    pub fn is_silhouette(&self, eye: glam::DVec4) -> bool {
        let e = eye.truncate() - eye.w * (self.a + self.b) * 0.5;
        match self.n1 {
            None => true,
            Some(n1) => e.dot(self.n0) * e.dot(n1) <= 0.0,
        }
    }
}

/// The silhouette candidates of `mesh` ([`Adjacency::silhouette_edges`]).
pub fn edges(mesh: &Mesh) -> Vec<Edge> {
    Adjacency::of(mesh).silhouette_edges(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_sphere_has_no_boundary_and_a_cube_has_twelve_creases() {
        let s = super::super::uv_sphere(8).unwrap();
        let e = edges(&s);
        assert!(e.iter().all(|e| e.n1.is_some()));
        // Euler on the welded sphere: V − E + F = 2, V = 2 poles + 16 slices × 7 rings.
        let faces = s.triangle_count();
        let verts = 2 + 16 * 7;
        assert_eq!(verts as i64 - e.len() as i64 + faces as i64, 2);
        // 12 cube edges + 6 face diagonals; the cube's faces are separate vertices but welded.
        assert_eq!(edges(&super::super::cube()).len(), 18);
    }

    #[test]
    fn degenerate_triangles_add_no_edges() {
        let mut s = super::super::uv_sphere(6).unwrap();
        let before = edges(&s).len();
        // A zero-area triangle on an existing edge and a collinear one.
        s.indices.extend_from_slice(&[7, 7, 8, 7, 8, 8]);
        assert_eq!(edges(&s).len(), before);
        assert!(edges(&s).iter().all(|e| e.n1.is_some()));
    }
}
