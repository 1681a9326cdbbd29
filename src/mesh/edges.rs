//! Edge adjacency, built once per mesh, for silhouette edges.
//!
//! Vertices are welded by exact position first, so the seams of texture coordinates do not
//! turn into boundaries. Degenerate triangles (no normal) are left out of the adjacency: they
//! have no facing, so they can neither make an edge a silhouette nor open a boundary.
//!
//! An edge is a silhouette for an eye at `eye` when (e·n0)(e·n1) ≤ 0, e being the vector from
//! the edge's midpoint to the eye and n0, n1 the normals of its two faces. A boundary edge
//! (one face) is always drawn. An edge shared by more than two faces (non-manifold) is
//! recorded once per extra face, paired with the first.

use std::collections::HashMap;

use glam::DVec3;

use super::Mesh;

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
    /// Whether the edge is drawn for an eye at `eye` (same space as the edge).
    pub fn is_silhouette(&self, eye: DVec3) -> bool {
        let e = eye - (self.a + self.b) * 0.5;
        match self.n1 {
            None => true,
            Some(n1) => e.dot(self.n0) * e.dot(n1) <= 0.0,
        }
    }
}

/// The edges of `mesh`, in a deterministic order.
pub fn edges(mesh: &Mesh) -> Vec<Edge> {
    let (id, welded) = super::topology::weld_ids(mesh);
    let id: Vec<usize> = id.into_iter().map(|i| i as usize).collect();
    let mut faces_of: HashMap<(usize, usize), Vec<(usize, DVec3)>> = HashMap::new();
    let mut order: Vec<(usize, usize)> = Vec::new();
    for t in 0..mesh.triangle_count() {
        let Some(n) = mesh.face_normal(t) else { continue };
        let tri = mesh.triangle(t);
        for k in 0..3 {
            let (i, j) = (tri[k], tri[(k + 1) % 3]);
            let key = (id[i].min(id[j]), id[i].max(id[j]));
            let entry = faces_of.entry(key).or_default();
            if entry.is_empty() {
                order.push(key);
            }
            entry.push((i, n));
        }
    }
    // The representative vertex index of each welded id.
    let mut vertex_of = vec![0usize; welded];
    for (v, &w) in id.iter().enumerate().rev() {
        vertex_of[w] = v;
    }
    let mut out = Vec::with_capacity(order.len());
    for key in order {
        let faces = &faces_of[&key];
        let (a, b) = (mesh.position(vertex_of[key.0]), mesh.position(vertex_of[key.1]));
        let n0 = faces[0].1;
        if faces.len() == 1 {
            out.push(Edge { a, b, n0, n1: None });
        }
        for f in &faces[1..] {
            out.push(Edge {
                a,
                b,
                n0,
                n1: Some(f.1),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_sphere_has_no_boundary_and_a_cube_has_twelve_creases() {
        let s = super::super::uv_sphere(8).unwrap();
        let e = edges(&s);
        assert!(e.iter().all(|e| e.n1.is_some()));
        // V - E + F = 2 on the welded sphere: V = 2 + 8*7*... ; check Euler directly.
        let faces = s.triangle_count();
        let verts = 2 + 16 * 7;
        assert_eq!(verts as i64 - e.len() as i64 + faces as i64, 2);
        let c = edges(&super::super::cube());
        // 12 cube edges + 6 face diagonals; the cube's faces are separate vertices but welded.
        assert_eq!(c.len(), 18);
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
