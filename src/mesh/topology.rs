//! Whether a mesh is a closed, consistently wound surface: what back-face culling may rely on.
//!
//! Vertices are welded by exact position, as the silhouette adjacency welds them (see
//! [`super::edges`]), so texture seams and the duplicated pole and seam vertices of the
//! procedural meshes do not open the surface. Degenerate triangles (no normal) are left out:
//! they cover no pixel, so they neither close nor open anything.
//!
//! A mesh is closed when every welded edge is used by exactly two triangles that traverse it
//! in opposite directions. Such a surface bounds a volume whose signed size tells which way it
//! is wound: positive when the counter-clockwise sides face outward (the renderer's front
//! faces), negative when the whole mesh is wound inside out. Seen from outside that volume,
//! the first surface a ray meets is always a face turned toward the ray's origin, so the faces
//! turned away can be culled without changing a pixel.

use rustc_hash::FxHashMap;

use super::Mesh;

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

/// One welded id per vertex: vertices at bit-identical positions share an id (+0.0 and −0.0
/// count as one). Ids are dense, in order of first appearance.
pub(crate) fn weld_ids(mesh: &Mesh) -> (Vec<u32>, usize) {
    let mut weld: FxHashMap<[u32; 3], u32> = FxHashMap::default();
    weld.reserve(mesh.positions.len());
    let ids = mesh
        .positions
        .iter()
        .map(|p| {
            let next = weld.len() as u32;
            *weld.entry(p.map(|c| (c + 0.0).to_bits())).or_insert(next)
        })
        .collect();
    (ids, weld.len())
}

/// The edges of a mesh grouped by their lower vertex (compressed rows): row `v` holds, for each
/// traversal of an edge {v, w} with w > v, the entry `w << 1 | d`, where d = 0 when the
/// triangle runs v→w and 1 when it runs w→v. Rows are sorted, so the traversals of one edge
/// sit together and each edge is judged from its row alone.
struct Pairs {
    start: Vec<u32>,
    entries: Vec<u32>,
}

impl Pairs {
    /// The edges of `triangles` (vertex ids below `n`, which is below 2^31; no triangle
    /// repeats a vertex).
    fn new(n: usize, triangles: &[[u32; 3]]) -> Pairs {
        let mut start = vec![0u32; n + 1];
        for t in triangles {
            for k in 0..3 {
                start[t[k].min(t[(k + 1) % 3]) as usize + 1] += 1;
            }
        }
        for v in 0..n {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut entries = vec![0u32; 3 * triangles.len()];
        for t in triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let (lo, entry) = if a < b { (a, b << 1) } else { (b, a << 1 | 1) };
                entries[fill[lo as usize] as usize] = entry;
                fill[lo as usize] += 1;
            }
        }
        for v in 0..n {
            entries[start[v] as usize..start[v + 1] as usize].sort_unstable();
        }
        Pairs { start, entries }
    }

    /// (boundary, inconsistent, non-manifold) edge counts, and the ends of every edge that is
    /// not traversed exactly once each way.
    fn classify(&self, n: usize) -> ([usize; 3], Vec<u32>) {
        let mut counts = [0usize; 3];
        let mut bad = Vec::new();
        for v in 0..n {
            let row = &self.entries[self.start[v] as usize..self.start[v + 1] as usize];
            let mut i = 0;
            while i < row.len() {
                let w = row[i] >> 1;
                let run = row[i..].iter().take_while(|&&e| e >> 1 == w).count();
                // Sorted: the v→w traversals (d = 0) come first.
                let up = row[i..i + run].iter().take_while(|&&e| e & 1 == 0).count();
                i += run;
                if (up, run - up) == (1, 1) {
                    continue;
                }
                bad.extend_from_slice(&[v as u32, w]);
                counts[match run {
                    1 => 0,
                    2 => 1,
                    _ => 2,
                }] += 1;
            }
        }
        (counts, bad)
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
///
/// Edges are first matched by vertex index; welding by position is needed only where that
/// leaves an edge unmatched (texture seams, duplicated poles), so only those vertices are
/// looked up by position. Each connected piece must enclose a volume of the same sign: a mesh
/// with one piece inside out and another not cannot be culled on one side.
pub fn closure(mesh: &Mesh) -> Closure {
    let n = mesh.positions.len();
    if n >= 1 << 31 {
        return Closure::NonManifold { edges: 0 };
    }
    let (triangles, volume6) = faces(mesh);
    if triangles.is_empty() {
        return Closure::NoVolume;
    }
    let (mut counts, bad) = Pairs::new(n, &triangles).classify(n);
    let mut id: Option<Vec<u32>> = None;
    if counts != [0; 3] {
        match weld_unmatched(mesh, &triangles, &bad) {
            Ok((welded, ids)) => {
                counts = welded;
                id = Some(ids);
            }
            Err(pinched) => return pinched,
        }
    }
    match counts {
        [b, _, _] if b > 0 => return Closure::Boundary { edges: b },
        [_, _, m] if m > 0 => return Closure::NonManifold { edges: m },
        [_, i, _] if i > 0 => return Closure::Inconsistent { edges: i },
        _ => {}
    }
    orientation(&triangles, volume6, id.as_deref())
}

/// The triangles with area, and per vertex the signed volumes (six times) and the largest
/// coordinate of the triangles it starts, summed per piece once the pieces are known.
fn faces(mesh: &Mesh) -> (Vec<[u32; 3]>, Vec<(f64, f64)>) {
    let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(mesh.triangle_count());
    let mut volume6 = vec![(0.0f64, f64::NAN); mesh.positions.len()];
    for t in 0..mesh.triangle_count() {
        let tri = mesh.triangle(t);
        let [a, b, c] = tri.map(|i| mesh.position(i));
        if super::face_normal(a, b, c).is_none() {
            continue;
        }
        let e = &mut volume6[tri[0]];
        e.0 += a.dot(b.cross(c));
        e.1 = a
            .abs()
            .max_element()
            .max(b.abs().max_element())
            .max(c.abs().max_element())
            .max(e.1.max(0.0));
        triangles.push(tri.map(|i| i as u32));
    }
    (triangles, volume6)
}

/// The (boundary, inconsistent, non-manifold) counts once the ends of the unmatched edges
/// `bad` are welded by exact position, with the welded id of every vertex; `Err` with the
/// verdict when welding pinches a triangle.
fn weld_unmatched(mesh: &Mesh, triangles: &[[u32; 3]], bad: &[u32]) -> Result<([usize; 3], Vec<u32>), Closure> {
    let n = mesh.positions.len();
    // Weld the vertices of the unmatched edges by exact position (+0.0 and −0.0 as one).
    let mut weld: FxHashMap<[u32; 3], u32> = FxHashMap::default();
    let mut ids: Vec<u32> = (0..n as u32).collect();
    let mut is_bad = vec![false; n];
    for &v in bad {
        if !std::mem::replace(&mut is_bad[v as usize], true) {
            let key = mesh.positions[v as usize].map(|c| (c + 0.0).to_bits());
            ids[v as usize] = *weld.entry(key).or_insert(v);
        }
    }
    // Only edges with an unmatched end can change (an edge between two matched vertices
    // keeps both ends, and cannot coincide with a welded one, whose end is a welded id):
    // every traversal touching such a vertex, as welded ids.
    let mut edges: Vec<u64> = Vec::new();
    let key = |a: u32, b: u32| ((ids[a as usize] as u64) << 32) | ids[b as usize] as u64;
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if is_bad[a as usize] || is_bad[b as usize] {
                edges.push(key(a, b));
            }
        }
    }
    if edges.iter().any(|&e| (e >> 32) as u32 == e as u32) {
        // Welding joined the two ends of an edge of a triangle with area: two distinct
        // vertices of one triangle share a position — a pinched surface culling cannot
        // rely on.
        return Err(Closure::NonManifold { edges: 1 });
    }
    edges.sort_unstable();
    let mut counts = [0; 3];
    let runs = |k: u64| {
        let at = edges.partition_point(|&x| x < k);
        edges[at..].iter().take_while(|&&x| x == k).count()
    };
    let mut i = 0;
    while i < edges.len() {
        let e = edges[i];
        let f = runs(e);
        i += f;
        let (a, b) = ((e >> 32) as u32, e as u32);
        let r = runs(((b as u64) << 32) | a as u64);
        if (f, r) == (1, 1) || (r > 0 && a > b) {
            continue;
        }
        counts[match f + r {
            1 => 0,
            2 => 1,
            _ => 2,
        }] += 1;
    }
    Ok((counts, ids))
}

/// Closed (outward or inside out) when every piece encloses a volume of one sign; `id` maps
/// vertices to their welded ids, where welding was needed.
fn orientation(triangles: &[[u32; 3]], volume6: Vec<(f64, f64)>, id: Option<&[u32]>) -> Closure {
    let n = volume6.len();
    // Orientation, piece by piece: the signed volume of each connected component.
    let id_of = |v: u32| id.map_or(v, |ids| ids[v as usize]);
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for t in triangles {
        let (a, b, c) = (
            root(&mut parent, id_of(t[0])),
            root(&mut parent, id_of(t[1])),
            root(&mut parent, id_of(t[2])),
        );
        parent[b as usize] = a;
        let c = root(&mut parent, c);
        parent[c as usize] = root(&mut parent, a);
    }
    // Each vertex's sums to its piece's root; a root that received none has no scale (NaN).
    let mut pieces = vec![(0.0f64, f64::NAN); n];
    for (v, &(vol, scale)) in volume6.iter().enumerate() {
        if scale.is_nan() {
            continue;
        }
        let r = root(&mut parent, id_of(v as u32)) as usize;
        pieces[r].0 += vol;
        pieces[r].1 = scale.max(pieces[r].1.max(0.0));
    }
    let volume6 = pieces;
    let mut sign = 0i8;
    // A root that received no triangle has no scale (NaN) and is no piece.
    for &(v, scale) in volume6.iter().filter(|(_, scale)| !scale.is_nan()) {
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
    fn an_index_shared_tetrahedron_is_judged_without_welding() {
        let tet = Mesh {
            name: "tetrahedron".into(),
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            normals: vec![[0.0, 0.0, 1.0]; 4],
            texcoords: None,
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
        let (ids, _) = weld_ids(&lod);
        let mut uses: FxHashMap<(u32, u32), i32> = FxHashMap::default();
        for t in lod.indices.chunks_exact(3) {
            for k in 0..3 {
                let (a, b) = (ids[t[k] as usize], ids[t[(k + 1) % 3] as usize]);
                *uses.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        let position_of: FxHashMap<u32, [f32; 3]> =
            (0..lod.positions.len()).map(|i| (ids[i], lod.positions[i])).collect();
        for ((a, b), n) in uses {
            if n == 1 {
                for v in [a, b] {
                    assert!(position_of[&v][1].abs() < 1e-6, "a boundary vertex left the rim");
                }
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
