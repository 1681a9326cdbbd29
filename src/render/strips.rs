//! Flat shading's triangle strips: in a strip, triangle k takes its flat values from vertex k,
//! so one vertex per strip position can carry the face values of the triangle it provokes
//! (`render/pack.rs` lays them out; `FlatLayout::Auto` chooses them). Two ways to chain a
//! mesh's triangles: in their own order ([`Strips::in_order`], one pass) and by walking the
//! adjacency ([`Strips::walk`]); [`Strips::new`] takes the first where it is already good.

use crate::mesh::Mesh;

/// The index that ends one strip and starts the next (primitive restart, 32-bit indices).
pub(crate) const RESTART: u32 = u32::MAX;

/// Flat shading's strip form of `mesh`: one output vertex per strip position. Degenerate
/// triangles (no face normal) are dropped, as the other layouts drop them.
pub(crate) struct Strips {
    /// The draw's indices: 0, 1, 2, … with [`RESTART`] between strips.
    pub indices: Vec<u32>,
    /// Per output vertex: the mesh vertex whose position (and texture coordinate) it has.
    pub source: Vec<u32>,
    /// Per output vertex: the triangle it provokes, or `u32::MAX` (a strip's last two).
    pub owner: Vec<u32>,
    /// How many strips.
    pub strips: usize,
}

impl Strips {
    /// Vertices per triangle drawn (1 for an endless strip, 3 for strips of one triangle).
    pub fn per_triangle(&self) -> f64 {
        let triangles = self.source.len() - 2 * self.strips;
        self.source.len() as f64 / triangles.max(1) as f64
    }

    /// The strips of `mesh`: its triangles chained in their own order where that is within
    /// 2% of one vertex per triangle (a mesh emitted band by band: 1.01 for the 256-stack
    /// sphere in row order, in a few milliseconds), else the walk ([`Strips::walk`]) where it
    /// does better (the sphere's tiles of quads: 1.004 at 256 stacks, in about 50 ms).
    pub fn new(mesh: &Mesh) -> Strips {
        let ordered = Strips::in_order(mesh);
        if ordered.per_triangle() <= 1.02 {
            return ordered;
        }
        let walked = Strips::walk(mesh);
        if walked.per_triangle() < ordered.per_triangle() {
            walked
        } else {
            ordered
        }
    }

    /// Chains the kept triangles in mesh order: the next triangle continues the strip when it
    /// has the edge of the strip's last two vertices in the direction the strip's parity needs
    /// (then it keeps its winding), else it starts a strip, from the corner that lets the
    /// triangle after it continue, if one does. One pass, no adjacency.
    pub fn in_order(mesh: &Mesh) -> Strips {
        let kept: Vec<u32> = (0..mesh.triangle_count())
            .filter(|&t| mesh.face_normal(t).is_some())
            .map(|t| t as u32)
            .collect();
        let tri = |t: u32| mesh.triangle(t as usize).map(|i| i as u32);
        // The corner of `c` after the directed edge a -> b, if `c` has that edge.
        let after = |c: [u32; 3], a: u32, b: u32| {
            (0..3)
                .find(|&k| c[k] == a && c[(k + 1) % 3] == b)
                .map(|k| c[(k + 2) % 3])
        };
        let mut out = Strips {
            indices: Vec::new(),
            source: Vec::new(),
            owner: Vec::new(),
            strips: 0,
        };
        let mut strip: Vec<u32> = Vec::new();
        let mut tris: Vec<u32> = Vec::new();
        for (i, &t) in kept.iter().enumerate() {
            let c = tri(t);
            if !strip.is_empty() {
                let k = strip.len() - 2;
                let (a, b) = if k.is_multiple_of(2) {
                    (strip[k], strip[k + 1])
                } else {
                    (strip[k + 1], strip[k])
                };
                if let Some(x) = after(c, a, b) {
                    strip.push(x);
                    tris.push(t);
                    continue;
                }
                out.push(&strip, &tris);
                strip.clear();
                tris.clear();
            }
            // The rotation whose last edge, reversed, the next triangle has (else the first).
            let next = kept.get(i + 1).map(|&u| tri(u));
            let r = (0..3)
                .find(|&r| next.is_some_and(|n| after(n, c[(r + 2) % 3], c[(r + 1) % 3]).is_some()))
                .unwrap_or(0);
            strip.extend([c[r], c[(r + 1) % 3], c[(r + 2) % 3]]);
            tris.push(t);
        }
        out.push(&strip, &tris);
        out
    }

    /// Appends one strip: its vertices (mesh indices) and the triangles its positions provoke.
    fn push(&mut self, strip: &[u32], tris: &[u32]) {
        if strip.is_empty() {
            return;
        }
        if self.strips > 0 {
            self.indices.push(RESTART);
        }
        self.strips += 1;
        for (k, &v) in strip.iter().enumerate() {
            self.indices.push(self.source.len() as u32);
            self.source.push(v);
            self.owner.push(tris.get(k).copied().unwrap_or(u32::MAX));
        }
    }

    /// Walks the triangles into strips. A strip continues from its k-th triangle across the
    /// edge of its last two vertices to the neighbour there, wound the same way (it has that
    /// edge reversed), so each triangle keeps its winding; vertices are matched by index, so
    /// texture seams end strips. Each strip starts from an unvisited triangle with the fewest
    /// unvisited neighbours (the one most likely to be stranded otherwise), preferring the
    /// latest to lose a neighbour, which keeps the walk local, and from whichever of its three
    /// edges gives the longest strip.
    pub fn walk(mesh: &Mesh) -> Strips {
        const NONE: u32 = u32::MAX;
        let count = mesh.triangle_count();
        let kept: Vec<bool> = (0..count).map(|t| mesh.face_normal(t).is_some()).collect();
        let corners: Vec<[u32; 3]> = mesh.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let tri = |t: usize| corners[t];
        // The kept triangles around each vertex (compressed rows).
        let n = mesh.positions.len();
        let mut start = vec![0u32; n + 1];
        for t in (0..count).filter(|&t| kept[t]) {
            for v in tri(t) {
                start[v as usize + 1] += 1;
            }
        }
        for v in 0..n {
            start[v + 1] += start[v];
        }
        // (triangle, corner) pairs, grouped by the corner's vertex.
        let mut fill = start.clone();
        let mut around = vec![(0u32, 0u8); start[n] as usize];
        for t in (0..count).filter(|&t| kept[t]) {
            for (k, v) in tri(t).into_iter().enumerate() {
                around[fill[v as usize] as usize] = (t as u32, k as u8);
                fill[v as usize] += 1;
            }
        }
        // neighbour[t][e]: the kept triangle across edge e (corner e to e + 1) of t that has
        // that edge reversed, if any (on a non-manifold edge, the first).
        let neighbour: Vec<[u32; 3]> = (0..count)
            .map(|t| {
                let c = tri(t);
                std::array::from_fn(|e| {
                    let (a, b) = (c[e], c[(e + 1) % 3]);
                    // Around b, a triangle whose corner after b is a.
                    let row = &around[start[b as usize] as usize..start[b as usize + 1] as usize];
                    row.iter()
                        .find(|&&(u, k)| u as usize != t && tri(u as usize)[(k as usize + 1) % 3] == a)
                        .map_or(NONE, |&(u, _)| u)
                })
            })
            .collect();
        let mut visited = vec![false; count];
        // Which trial walk last claimed a triangle (a strip may loop back to its start).
        let mut trial = vec![u32::MAX; count];
        let walk = |seed: usize, rotation: usize, visited: &[bool], trial: &mut [u32], id: u32| {
            let c = tri(seed);
            let mut strip = vec![c[rotation], c[(rotation + 1) % 3], c[(rotation + 2) % 3]];
            let mut tris = vec![seed as u32];
            trial[seed] = id;
            loop {
                let k = strip.len() - 2;
                let (a, b) = (strip[k], strip[k + 1]);
                let Some(&last) = tris.last() else { break };
                let last = last as usize;
                let d = tri(last);
                let Some(e) = (0..3).find(|&e| {
                    let (p, q) = (d[e], d[(e + 1) % 3]);
                    (p == a && q == b) || (p == b && q == a)
                }) else {
                    break;
                };
                let u = neighbour[last][e];
                if u == NONE || visited[u as usize] || trial[u as usize] == id {
                    break;
                }
                trial[u as usize] = id;
                let third = tri(u as usize).into_iter().find(|&v| v != a && v != b);
                let Some(x) = third else { break };
                tris.push(u);
                strip.push(x);
            }
            (strip, tris)
        };
        // Unvisited neighbours per triangle, and a stack of candidates per count (an entry is
        // stale once its triangle is visited or its count has changed).
        let mut free: Vec<u8> = (0..count)
            .map(|t| neighbour[t].iter().filter(|&&u| u != NONE).count() as u8)
            .collect();
        let mut stacks: [Vec<u32>; 4] = Default::default();
        for t in (0..count).rev().filter(|&t| kept[t]) {
            stacks[free[t] as usize].push(t as u32);
        }
        let mut out = Strips {
            indices: Vec::new(),
            source: Vec::new(),
            owner: Vec::new(),
            strips: 0,
        };
        let mut trials = 0u32;
        loop {
            let mut seed = None;
            for (k, stack) in stacks.iter_mut().enumerate() {
                while let Some(t) = stack.pop() {
                    if !visited[t as usize] && free[t as usize] as usize == k {
                        seed = Some(t as usize);
                        break;
                    }
                }
                if seed.is_some() {
                    break;
                }
            }
            let Some(seed) = seed else { break };
            let mut best: Option<(Vec<u32>, Vec<u32>)> = None;
            for rotation in 0..3 {
                trials += 1;
                let w = walk(seed, rotation, &visited, &mut trial, trials);
                if best.as_ref().is_none_or(|b| w.1.len() > b.1.len()) {
                    best = Some(w);
                }
            }
            let Some((strip, tris)) = best else { break };
            out.push(&strip, &tris);
            for &t in &tris {
                visited[t as usize] = true;
            }
            for &t in &tris {
                for u in neighbour[t as usize] {
                    if u != NONE && !visited[u as usize] {
                        // Saturating: on a non-manifold edge (or a duplicated triangle) u may be
                        // t's neighbour without t being u's.
                        free[u as usize] = free[u as usize].saturating_sub(1);
                        stacks[free[u as usize] as usize].push(u);
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{cube, torus, uv_sphere};
    use crate::render::{FlatFaces, FlatLayout};

    /// Every kept triangle is drawn once, wound as in the mesh, by the strip position that
    /// carries its face values; degenerate ones are not drawn.
    #[test]
    fn strips_draw_each_triangle_once_wound_as_the_mesh_from_its_own_vertex() {
        let mut open = uv_sphere(8).unwrap();
        // Cut a hole and add a degenerate triangle: strips must stop at the boundary.
        open.indices.drain(30..60);
        open.indices.extend_from_slice(&[0, 0, 1]);
        // Reordered for the vertex cache, the sphere no longer chains in order: the walk's case.
        let mut shuffled = uv_sphere(16).unwrap();
        shuffled.optimize();
        let meshes = [uv_sphere(16).unwrap(), torus(12).unwrap(), cube(), open, shuffled];
        for (m, s) in meshes
            .iter()
            .flat_map(|m| [(m, Strips::in_order(m)), (m, Strips::walk(m)), (m, Strips::new(m))])
        {
            let mut drawn = vec![0; m.triangle_count()];
            for strip in s.indices.split(|&i| i == RESTART) {
                assert!(strip.len() >= 3, "{}: a strip of {} vertices", m.name, strip.len());
                assert!(
                    strip.windows(2).all(|w| w[1] == w[0] + 1),
                    "{}: one vertex per position",
                    m.name
                );
                for k in 0..strip.len() - 2 {
                    // Vulkan's strip order: (k, k+1, k+2), odd k as (k, k+2, k+1).
                    let v = if k % 2 == 0 {
                        [strip[k], strip[k + 1], strip[k + 2]]
                    } else {
                        [strip[k], strip[k + 2], strip[k + 1]]
                    };
                    let t = s.owner[v[0] as usize];
                    assert_ne!(t, u32::MAX, "{}: position {k} provokes nothing", m.name);
                    drawn[t as usize] += 1;
                    let corners = v.map(|i| s.source[i as usize] as usize);
                    let orig = m.triangle(t as usize);
                    let r = (0..3)
                        .find(|&r| orig[r] == corners[0])
                        .expect("a corner of its triangle");
                    assert_eq!(
                        corners,
                        [orig[r], orig[(r + 1) % 3], orig[(r + 2) % 3]],
                        "{}: triangle {t}",
                        m.name
                    );
                }
                // The last two positions provoke nothing.
                assert!(strip[strip.len() - 2..]
                    .iter()
                    .all(|&i| s.owner[i as usize] == u32::MAX));
            }
            for (t, &n) in drawn.iter().enumerate() {
                let expected = m.face_normal(t).is_some() as u32;
                assert_eq!(n, expected, "{}: triangle {t} drawn {n} times", m.name);
            }
        }
    }

    /// Meshes that are not manifold — a triangle given twice, three triangles on one edge,
    /// a neighbour wound the other way — still give strips that draw each triangle once. (The
    /// soups found the walk's free-neighbour count going below zero, a panic, before it
    /// saturated.)
    #[test]
    fn non_manifold_meshes_strip_without_panicking() {
        let mut m = uv_sphere(6).unwrap();
        let first: Vec<u32> = m.indices[..3].to_vec();
        // The first triangle twice, and a fin on its first edge, and that edge's
        // neighbour again wound backwards.
        let apex = m.positions.len() as u32;
        m.positions.push([0.3, 1.4, 0.2]);
        m.normals.push([0.0, 1.0, 0.0]);
        m.texcoords.as_mut().expect("the sphere has texcoords").push([0.0, 0.0]);
        m.indices.extend_from_slice(&first);
        m.indices.extend_from_slice(&[first[0], first[1], apex]);
        m.indices.extend_from_slice(&[first[1], first[0], apex]);
        // And triangle soups over a few shared vertices: every edge many times, both ways.
        let mut meshes = vec![m];
        let mut x = 12345u64;
        let mut next = |n: u64| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 33) % n
        };
        for k in 0..2000 {
            let mut soup = cube();
            let v = [6, 8, 12, 24][k % 4];
            soup.indices = (0..3 * (4 + next(60))).map(|_| next(v) as u32).collect();
            meshes.push(soup);
        }
        for m in &meshes {
            for s in [Strips::in_order(m), Strips::walk(m), Strips::new(m)] {
                let drawn = s.owner.iter().filter(|&&t| t != u32::MAX).count();
                let kept = (0..m.triangle_count()).filter(|&t| m.face_normal(t).is_some()).count();
                assert_eq!(drawn, kept, "{}", m.name);
                let mut seen = std::collections::HashSet::new();
                assert!(s.owner.iter().filter(|&&t| t != u32::MAX).all(|&t| seen.insert(t)));
            }
        }
    }

    /// The procedural solids chain into long strips (their tiles of quads, walked), and the
    /// walk finds them again once the order is lost: about one vertex per triangle. Under a
    /// face point (each face alone) that is fewer shaded vertices than their list, so
    /// `FlatLayout::Auto` draws them as strips; with their quads' triangles sharing a vertex,
    /// the list shades fewer, and is drawn.
    #[test]
    fn procedural_solids_need_about_one_vertex_per_triangle_in_strips() {
        for m in [uv_sphere(64).unwrap(), uv_sphere(256).unwrap(), torus(128).unwrap()] {
            let s = Strips::new(&m);
            assert!(
                s.per_triangle() < 1.02,
                "{}: {:.3} per triangle",
                m.name,
                s.per_triangle()
            );
            let alone = FlatFaces::new(&m, false);
            assert_eq!(
                FlatLayout::Auto.for_mesh(Some(&s), &alone, &m),
                FlatLayout::Strips,
                "{}",
                m.name
            );
            let shared = FlatFaces::new(&m, true);
            assert_eq!(
                FlatLayout::Auto.for_mesh(Some(&s), &shared, &m),
                FlatLayout::Indexed,
                "{}",
                m.name
            );
            let mut shuffled = m.clone();
            shuffled.optimize();
            let (ordered, walked) = (Strips::in_order(&shuffled), Strips::walk(&shuffled));
            assert!(
                ordered.per_triangle() > 1.5,
                "{}: {:.3} in order",
                m.name,
                ordered.per_triangle()
            );
            assert!(
                walked.per_triangle() < 1.05,
                "{}: {:.3} walked",
                m.name,
                walked.per_triangle()
            );
        }
        // A cube's faces cannot chain far: it stays an indexed list.
        let c = cube();
        assert_eq!(
            FlatLayout::Auto.for_mesh(None, &FlatFaces::new(&c, false), &c),
            FlatLayout::Indexed
        );
    }
}
