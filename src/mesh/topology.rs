//! Whether a mesh is a closed, consistently wound surface: what back-face culling may rely on.
//!
//! It reads the mesh's [`Adjacency`], the one the silhouettes read too: vertices welded by
//! exact position, degenerate triangles left out.
//!
//! A mesh is closed when every welded edge is used by exactly two triangles that traverse it
//! in opposite directions. Such a surface bounds a volume whose signed size tells which way it
//! is wound: positive when the counter-clockwise sides face outward (the renderer's front
//! faces), negative when the whole mesh is wound inside out. Seen from outside that volume,
//! the first surface a ray meets is always a face turned toward the ray's origin, so the faces
//! turned away can be culled without changing a pixel.

use super::{Adjacency, Mesh};

/// What the topology of a mesh allows the rasteriser to skip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Closure {
    /// Closed and consistently wound: counter-clockwise faces point out of the volume when
    /// `outward`, into it otherwise.
    Closed {
        /// Whether the counter-clockwise side faces outward (signed volume > 0).
        outward: bool,
    },
    /// Some edge has one triangle (a hole or a rim): `edges` of them.
    Boundary {
        /// How many welded edges are used by one triangle only.
        edges: usize,
    },
    /// Some edge is used by more than two triangles.
    NonManifold {
        /// How many welded edges are used by three or more triangles.
        edges: usize,
    },
    /// Two triangles traverse some edge in the same direction (their windings disagree).
    Inconsistent {
        /// How many welded edges are traversed twice the same way.
        edges: usize,
    },
    /// Closed, but some piece encloses no volume to tell outside from inside (a flat, folded
    /// sheet).
    NoVolume,
    /// Closed, but some pieces are wound outward and others inside out.
    MixedOrientation,
}

impl Closure {
    /// Whether back-face (or, wound inside out, front-face) culling is exact for this mesh
    /// seen from outside.
    pub fn is_closed(self) -> bool {
        matches!(self, Closure::Closed { .. })
    }
}

impl std::fmt::Display for Closure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Closure::Closed { outward: true } => write!(f, "closed, wound outward"),
            Closure::Closed { outward: false } => write!(f, "closed, wound inside out"),
            Closure::Boundary { edges } => write!(f, "open ({edges} boundary edges)"),
            Closure::NonManifold { edges } => write!(f, "non-manifold ({edges} edges shared by 3+ faces)"),
            Closure::Inconsistent { edges } => {
                write!(f, "inconsistently wound ({edges} edges traversed twice one way)")
            }
            Closure::NoVolume => write!(f, "closed but encloses no volume"),
            Closure::MixedOrientation => write!(f, "closed, but some pieces are wound inside out"),
        }
    }
}

/// A mesh's closure as whoever built it knows it, tied to the exact positions and indices it
/// was claimed for by a fingerprint: once either is edited the claim no longer applies and
/// the mesh is analysed again, so a stale claim cannot cull the wrong side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KnownClosure {
    closure: Closure,
    fingerprint: u64,
}

impl KnownClosure {
    /// Records `closure` for `mesh` as it is now.
    pub fn claim(mesh: &Mesh, closure: Closure) -> KnownClosure {
        KnownClosure {
            closure,
            fingerprint: mesh.fingerprint(),
        }
    }

    /// The claimed closure, if `mesh` still has the positions and indices it was made for.
    pub fn of(&self, mesh: &Mesh) -> Option<Closure> {
        (mesh.fingerprint() == self.fingerprint).then_some(self.closure)
    }
}

/// Union-find root of `v`, halving the path on the way.
fn root(parent: &mut [u32], mut v: u32) -> u32 {
    while parent[v as usize] != v {
        let up = parent[parent[v as usize] as usize];
        parent[v as usize] = up;
        v = up;
    }
    v
}

/// How `mesh` closes (see the module docs).
pub fn closure(mesh: &Mesh) -> Closure {
    closure_of(mesh, &Adjacency::of(mesh))
}

/// How `mesh` closes, from its adjacency `adj`. Each connected piece must enclose a volume of
/// the same sign: a mesh with one piece inside out and another not cannot be culled on one
/// side.
pub fn closure_of(mesh: &Mesh, adj: &Adjacency) -> Closure {
    if adj.triangles.is_empty() {
        return Closure::NoVolume;
    }
    // (boundary, inconsistent, non-manifold) welded edges.
    let mut counts = [0usize; 3];
    for run in adj.edges() {
        let up = run.iter().filter(|t| t.forward).count();
        match (run.len(), up) {
            (2, 1) => {}
            (1, _) => counts[0] += 1,
            (2, _) => counts[1] += 1,
            _ => counts[2] += 1,
        }
    }
    match counts {
        [b, _, _] if b > 0 => return Closure::Boundary { edges: b },
        [_, _, m] if m > 0 => return Closure::NonManifold { edges: m },
        [_, i, _] if i > 0 => return Closure::Inconsistent { edges: i },
        _ => {}
    }
    orientation(mesh, adj)
}

/// Closed (outward or inside out) when every piece encloses a volume of one sign.
fn orientation(mesh: &Mesh, adj: &Adjacency) -> Closure {
    let corners = |t: u32| mesh.triangle(t as usize).map(|i| adj.weld[i]);
    let mut parent: Vec<u32> = (0..adj.welded as u32).collect();
    for &t in &adj.triangles {
        let [a, b, c] = corners(t).map(|v| root(&mut parent, v));
        parent[b as usize] = a;
        let c = root(&mut parent, c);
        parent[c as usize] = root(&mut parent, a);
    }
    // Six times the signed volume of each piece, and its largest coordinate (its scale).
    let mut pieces = vec![(0.0f64, f64::NAN); adj.welded];
    for &t in &adj.triangles {
        let [a, b, c] = mesh.triangle(t as usize).map(|i| mesh.position(i));
        let r = root(&mut parent, corners(t)[0]) as usize;
        let scale = [a, b, c].iter().map(|p| p.abs().max_element()).fold(0.0, f64::max);
        pieces[r] = (pieces[r].0 + a.dot(b.cross(c)), scale.max(pieces[r].1.max(0.0)));
    }
    let mut sign = 0i8;
    // A root that received no triangle has no scale (NaN) and is no piece.
    for &(v, scale) in pieces.iter().filter(|(_, scale)| !scale.is_nan()) {
        if !v.is_finite() || v.abs() <= 1e-9 * scale.powi(3) {
            return Closure::NoVolume;
        }
        let s = if v > 0.0 { 1 } else { -1 };
        if sign != 0 && s != sign {
            return Closure::MixedOrientation;
        }
        sign = s;
    }
    Closure::Closed { outward: sign > 0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{cube, plane, torus, uv_sphere, Mesh};

    /// What the renderer relies on: the builder's claim while it applies, else the analysis.
    fn known_or_analysed(mesh: &Mesh) -> Closure {
        mesh.known_closure
            .and_then(|k| k.of(mesh))
            .unwrap_or_else(|| closure(mesh))
    }

    #[test]
    fn procedural_solids_are_closed_and_wound_outward_as_their_builders_claim() {
        let meshes = (2..=40)
            .chain([63, 64, 127, 256])
            .map(|n| uv_sphere(n).unwrap())
            .chain((3..=40).chain([64, 128]).map(|n| torus(n).unwrap()))
            .chain([cube()]);
        for m in meshes {
            assert_eq!(closure(&m), Closure::Closed { outward: true }, "{}", m.name);
            let claim = m.known_closure.expect("procedural solids claim their closure");
            assert_eq!(claim.of(&m), Some(closure(&m)), "{}", m.name);
        }
    }

    #[test]
    fn a_claimed_closure_no_longer_applies_once_the_mesh_is_edited() {
        let m = uv_sphere(8).unwrap();
        assert_eq!(known_or_analysed(&m), Closure::Closed { outward: true });
        // Wound inside out: the claim would cull the wrong side, so it must be dropped.
        let mut flipped = m.clone();
        for t in flipped.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        assert_eq!(flipped.known_closure.and_then(|k| k.of(&flipped)), None);
        assert_eq!(known_or_analysed(&flipped), Closure::Closed { outward: false });
        // Moved (a mirror of the positions turns it inside out too).
        let mut mirrored = m.clone();
        mirrored.positions.iter_mut().for_each(|p| p[0] = -p[0]);
        assert_eq!(known_or_analysed(&mirrored), Closure::Closed { outward: false });
        // Opened.
        let mut opened = m.clone();
        opened.indices.truncate(opened.indices.len() - 3);
        assert_eq!(known_or_analysed(&opened), Closure::Boundary { edges: 3 });
        // Renumbered by `optimize`: the same surface, and the claim is carried over.
        let mut optimized = m.clone();
        optimized.optimize();
        assert_ne!(optimized.indices, m.indices);
        assert!(optimized.known_closure.and_then(|k| k.of(&optimized)).is_some());
    }

    #[test]
    fn a_plane_is_open_and_a_flipped_cube_is_inside_out() {
        assert_eq!(closure(&plane()), Closure::Boundary { edges: 4 });
        let mut c = cube();
        for t in c.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        assert_eq!(closure(&c), Closure::Closed { outward: false });
    }

    #[test]
    fn one_flipped_triangle_or_a_missing_one_opens_the_sphere() {
        let s = uv_sphere(6).unwrap();
        let mut flipped = s.clone();
        flipped.indices.swap(31, 32);
        assert_eq!(closure(&flipped), Closure::Inconsistent { edges: 3 });
        let mut holed = s.clone();
        holed.indices.truncate(holed.indices.len() - 3);
        assert_eq!(closure(&holed), Closure::Boundary { edges: 3 });
        let mut fin = s;
        // A second copy of one triangle: each of its edges is then used by three triangles.
        let extra: Vec<u32> = fin.indices[..3].to_vec();
        fin.indices.extend(extra);
        assert!(matches!(closure(&fin), Closure::NonManifold { .. }));
    }

    #[test]
    fn two_pieces_must_be_wound_the_same_way() {
        let (a, mut b) = (cube(), uv_sphere(4).unwrap());
        let join = |a: &Mesh, b: &Mesh| {
            let mut m = a.clone();
            let base = m.positions.len() as u32;
            m.positions.extend(b.positions.iter().map(|p| [p[0] + 5.0, p[1], p[2]]));
            m.normals.extend(&b.normals);
            m.texcoords = None;
            m.indices.extend(b.indices.iter().map(|i| i + base));
            m
        };
        assert_eq!(closure(&join(&a, &b)), Closure::Closed { outward: true });
        for t in b.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        assert_eq!(closure(&join(&a, &b)), Closure::MixedOrientation);
    }

    #[test]
    fn degenerate_triangles_neither_open_nor_close() {
        let mut s = uv_sphere(6).unwrap();
        s.indices.extend_from_slice(&[7, 7, 8, 7, 8, 8]);
        assert_eq!(closure(&s), Closure::Closed { outward: true });
    }

    #[test]
    fn an_index_shared_tetrahedron_is_judged_by_its_edges() {
        let tet = Mesh {
            name: "tetrahedron".into(),
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            normals: vec![[0.0, 0.0, 1.0]; 4],
            texcoords: None,
            colors: None,
            tangents: None,
            skin: None,
            morphs: None,
            indices: vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3],
            known_closure: None,
        };
        assert_eq!(closure(&tet), Closure::Closed { outward: true });
        let mut flipped = tet.clone();
        flipped.indices.swap(1, 2);
        assert_eq!(closure(&flipped), Closure::Inconsistent { edges: 3 });
        let mut holed = tet.clone();
        holed.indices.truncate(9);
        assert_eq!(closure(&holed), Closure::Boundary { edges: 3 });
        let mut fin = tet;
        fin.indices.extend_from_slice(&[0, 2, 1]);
        assert_eq!(closure(&fin), Closure::NonManifold { edges: 3 });
    }

    #[test]
    fn a_level_of_detail_keeps_its_boundary_and_its_texture_seam() {
        // The upper half of a fine sphere: an open rim at the equator, and the texture seam
        // (u = 0 and u = 1 at the same points) running down one side.
        let full = uv_sphere(48).unwrap();
        let mut half = full.clone();
        half.indices = full
            .indices
            .chunks_exact(3)
            .filter(|t| t.iter().all(|&i| full.positions[i as usize][1] >= -1e-6))
            .flatten()
            .copied()
            .collect();
        half.optimize();
        let Closure::Boundary { edges: rim } = closure(&half) else {
            panic!("the half sphere is open")
        };
        let (lod, reached) = half.simplified(0.02);
        assert!(
            lod.triangle_count() * 3 < half.triangle_count(),
            "{} triangles",
            lod.triangle_count()
        );
        assert!(reached <= 0.02, "reached {reached}");
        // The rim is locked: as many boundary edges, every one of them still on the equator.
        assert_eq!(closure(&lod), Closure::Boundary { edges: rim });
        let adj = Adjacency::of(&lod);
        for run in adj.edges().filter(|run| run.len() == 1) {
            for v in run[0].ends {
                assert!(
                    lod.positions[v as usize][1].abs() < 1e-6,
                    "a boundary vertex left the rim"
                );
            }
        }
        // The seam is kept: no triangle's texture coordinates span it (u from ~0 to ~1).
        let uv = lod.texcoords.as_ref().unwrap();
        for t in lod.indices.chunks_exact(3) {
            let us: Vec<f32> = t.iter().map(|&i| uv[i as usize][0]).collect();
            let span = us.iter().copied().fold(f32::MIN, f32::max) - us.iter().copied().fold(f32::MAX, f32::min);
            assert!(span < 0.5, "a triangle crosses the texture seam: u {us:?}");
        }
    }
}
