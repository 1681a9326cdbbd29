//! Flat shading's face groups: which faces may share one provoking vertex, and which vertex.
//!
//! A flat face takes its colour from its provoking vertex, so in an indexed list every face
//! needs a vertex of its own carrying its face values: about one vertex per triangle, twice
//! what Gouraud shades on a closed mesh. Two faces can share one where they share a corner and
//! their values agree. Under distant lights with Lambert's model (no face point, see
//! `VertexFormat::face_point`) a face's colour depends on its normal alone, so faces whose
//! normals lie within [`COPLANAR_RAD`] of each other are grouped, and every face of a group is
//! shaded with the normal of its first face (its *lead*).
//!
//! That is what the procedural solids need: each quad of the sphere and of the torus is planar
//! (an isosceles trapezoid, by symmetry), but its two triangles' normals, computed from f32
//! corners, differ by about 1e-6 rad. Grouped, a quad needs one vertex where it needed two, as
//! many as Gouraud shades.
//!
//! Then each group is given one of the corners all its faces share, no vertex serving two
//! groups: a bipartite matching, made greedily and completed by short augmenting paths. A group
//! left unmatched gets a copy of a corner.

use crate::mesh::Mesh;

/// No group, no vertex.
pub(crate) const NONE: u32 = u32::MAX;

/// Faces whose unit normals are this close (|n1 × n2|, radians) are shaded alike. The colour
/// of a face moves by at most this times c_r·c_l per channel: under a 400th of an 8-bit step at
/// c_l = 1, so a pixel changes, by one step, only where its value lies that close to a rounding
/// boundary (`ashade bench --ab` counts them).
pub(crate) const COPLANAR_RAD: f64 = 1e-5;

/// How far an augmenting path may search, in groups, before a group takes a copy instead.
const SEARCH_LIMIT: usize = 64;

/// Flat shading's faces in groups that share a provoking vertex.
pub(crate) struct FaceGroups {
    /// Per triangle: its group, or [`NONE`] for a degenerate one (dropped, as every flat layout
    /// drops it).
    pub group: Vec<u32>,
    /// Per group: the triangle whose face values shade all of its faces.
    pub lead: Vec<u32>,
    /// Per group: the corners (mesh vertices) all its faces share, [`NONE`]-padded.
    corners: Vec<[u32; 3]>,
}

impl FaceGroups {
    /// Every kept face alone: what a face point (a point light, a highlight) needs, since
    /// there each face's colour depends on its own centroid.
    pub fn singles(mesh: &Mesh) -> FaceGroups {
        let mut g = FaceGroups {
            group: vec![NONE; mesh.triangle_count()],
            lead: Vec::new(),
            corners: Vec::new(),
        };
        for t in 0..mesh.triangle_count() {
            if mesh.face_normal(t).is_some() {
                g.group[t] = g.lead.len() as u32;
                g.lead.push(t as u32);
                g.corners.push(mesh.triangle(t).map(|i| i as u32));
            }
        }
        g
    }

    /// Faces grouped where their normals agree within [`COPLANAR_RAD`] (see the module docs).
    /// Consecutive faces sharing an edge pair first; then, in triangle order, a face still
    /// alone takes, of its corners, the one with the most faces around it still alone whose
    /// normals agree with its own, and groups with them. Every member agrees with the lead, so
    /// a gently curved surface never drifts into one group.
    pub fn coplanar(mesh: &Mesh) -> FaceGroups {
        let n = mesh.positions.len();
        let count = mesh.triangle_count();
        let normals: Vec<_> = (0..count).map(|t| mesh.face_normal(t)).collect();
        let limit = COPLANAR_RAD * COPLANAR_RAD;
        let agree = |a: glam::DVec3, b: glam::DVec3| a.dot(b) > 0.0 && a.cross(b).length_squared() <= limit;
        let mut g = FaceGroups {
            group: vec![NONE; count],
            lead: Vec::new(),
            corners: Vec::new(),
        };
        // First, consecutive faces that share an edge and agree pair up: the procedural solids
        // emit each quad's two triangles together, and this finds them without the search
        // below (a third of the time for the 256-stack sphere).
        let mut t = 0;
        while t + 1 < count {
            let (a, b) = (mesh.triangle(t), mesh.triangle(t + 1));
            let mut shared = a.map(|c| if b.contains(&c) { c as u32 } else { NONE });
            let pair = match (normals[t], normals[t + 1]) {
                (Some(na), Some(nb)) => shared.iter().filter(|&&c| c != NONE).count() == 2 && agree(na, nb),
                _ => false,
            };
            if !pair {
                t += 1;
                continue;
            }
            shared.sort_unstable(); // the shared corners first, NONE last
            let id = g.lead.len() as u32;
            g.group[t] = id;
            g.group[t + 1] = id;
            g.lead.push(t as u32);
            g.corners.push(shared);
            t += 2;
        }
        // The faces still alone around each vertex, in compressed rows.
        let rest: Vec<u32> = (0..count)
            .filter(|&t| normals[t].is_some() && g.group[t] == NONE)
            .map(|t| t as u32)
            .collect();
        let mut start = vec![0u32; n + 1];
        for &t in &rest {
            for c in mesh.triangle(t as usize) {
                start[c + 1] += 1;
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut around = vec![0u32; start[n] as usize];
        for &t in &rest {
            for c in mesh.triangle(t as usize) {
                around[fill[c] as usize] = t;
                fill[c] += 1;
            }
        }
        let faces_at = |v: u32| &around[start[v as usize] as usize..start[v as usize + 1] as usize];
        // The ungrouped faces around t's corners, each once, with the corners it is around
        // (a bit per corner) and whether it agrees with t.
        let mut near: Vec<(u32, u8)> = Vec::with_capacity(32);
        for t in rest.into_iter().map(|t| t as usize) {
            let Some(nt) = normals[t] else { continue };
            if g.group[t] != NONE {
                continue;
            }
            let tri = mesh.triangle(t).map(|i| i as u32);
            near.clear();
            for (k, &v) in tri.iter().enumerate() {
                for &u in faces_at(v) {
                    if u as usize == t || g.group[u as usize] != NONE {
                        continue;
                    }
                    match near.iter_mut().find(|(f, _)| *f == u) {
                        Some((_, corners)) => *corners |= 1 << k,
                        None => near.push((u, 1 << k)),
                    }
                }
            }
            near.retain(|&(u, _)| normals[u as usize].is_some_and(|nu| agree(nt, nu)));
            // The first corner with the most partners (max_by_key keeps the last of equals).
            let partners = |k: usize| near.iter().filter(|(_, c)| c & (1 << k) != 0).count();
            let best = (0..3).rev().max_by_key(|&k| partners(k)).unwrap_or(0);
            let id = g.lead.len() as u32;
            g.group[t] = id;
            let mut corners = tri;
            for &(u, around) in &near {
                if around & (1 << best) == 0 {
                    continue;
                }
                g.group[u as usize] = id;
                let other = mesh.triangle(u as usize);
                for c in &mut corners {
                    if !other.contains(&(*c as usize)) {
                        *c = NONE;
                    }
                }
            }
            corners.sort_unstable(); // the shared corners first, NONE last
            g.lead.push(t as u32);
            g.corners.push(corners);
        }
        g
    }

    /// How many groups.
    pub fn len(&self) -> usize {
        self.lead.len()
    }

    /// A corner every face of group `g` has.
    pub fn shared_corner(&self, g: usize) -> u32 {
        self.corners[g][0]
    }

    /// The triangle whose face values shade triangle `t`, if `t` is kept.
    pub fn lead_of(&self, t: usize) -> Option<usize> {
        let g = *self.group.get(t)?;
        (g != NONE).then(|| self.lead[g as usize] as usize)
    }

    /// Per group, the mesh vertex that provokes it, or [`NONE`] where every corner it could
    /// take serves another group (it then needs a copy). `vertices`: the mesh's vertex count.
    pub fn provoking_corners(&self, vertices: usize) -> Vec<u32> {
        let mut holder = vec![NONE; vertices]; // per vertex: the group it provokes
        let mut held = vec![NONE; self.len()]; // per group: its vertex
        let candidates = |g: usize| self.corners[g].into_iter().take_while(|&c| c != NONE);
        for (g, vertex) in held.iter_mut().enumerate() {
            if let Some(c) = candidates(g).find(|&c| holder[c as usize] == NONE) {
                holder[c as usize] = g as u32;
                *vertex = c;
            }
        }
        // Augmenting paths, breadth first: a group unmatched takes a corner held by a group
        // that can move to another free one, and so on, up to SEARCH_LIMIT groups away.
        let mut via = vec![NONE; vertices]; // per vertex reached: the group that reached it
        let mut seen = vec![NONE; vertices]; // per vertex: the search that reached it
        for g in 0..self.len() {
            if held[g] != NONE {
                continue;
            }
            let mut queue = vec![g as u32];
            let mut head = 0;
            let mut free = NONE;
            'search: while head < queue.len() && queue.len() <= SEARCH_LIMIT {
                let h = queue[head];
                head += 1;
                for c in candidates(h as usize) {
                    if seen[c as usize] == g as u32 {
                        continue;
                    }
                    seen[c as usize] = g as u32;
                    via[c as usize] = h;
                    if holder[c as usize] == NONE {
                        free = c;
                        break 'search;
                    }
                    queue.push(holder[c as usize]);
                }
            }
            // Walk the path back: each group takes the vertex it reached, freeing its own.
            let mut c = free;
            while c != NONE {
                let h = via[c as usize];
                let freed = held[h as usize];
                held[h as usize] = c;
                holder[c as usize] = h;
                c = freed;
            }
        }
        held
    }
}

/// Vertex shader invocations of an indexed triangle list as lavapipe's draw module runs one
/// (Mesa's `draw_pt_vsplit.c`): segments of up to 1023 indices, each starting with an empty
/// 256-entry cache addressed by index modulo 256. `FlatLayout::Auto` compares it with the
/// vertices of strips, each shaded once.
pub(crate) fn shaded_vertices(indices: &[u32]) -> usize {
    let mut shaded = 0;
    for segment in indices.chunks(1023) {
        let mut cache = [NONE; 256];
        for &i in segment {
            let slot = &mut cache[i as usize % 256];
            if *slot != i {
                *slot = i;
                shaded += 1;
            }
        }
    }
    shaded
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{cube, torus, uv_sphere};

    #[test]
    fn the_procedural_quads_group_in_pairs_and_every_group_gets_a_corner() {
        for m in [uv_sphere(64).unwrap(), uv_sphere(256).unwrap(), torus(64).unwrap()] {
            let g = FaceGroups::coplanar(&m);
            let held = g.provoking_corners(m.positions.len());
            let copies = held.iter().filter(|&&c| c == NONE).count();
            // Two triangles a quad, one at the poles.
            assert!(
                g.len() as f64 <= 0.55 * m.triangle_count() as f64,
                "{}: {} groups",
                m.name,
                g.len()
            );
            assert!(copies * 100 <= g.len(), "{}: {copies} copies of {}", m.name, g.len());
            let mut taken = std::collections::HashSet::new();
            for (k, &c) in held.iter().enumerate() {
                if c == NONE {
                    continue;
                }
                assert!(taken.insert(c), "{}: vertex {c} provokes two groups", m.name);
                // The vertex is a corner of every face of its group.
                for t in (0..m.triangle_count()).filter(|&t| g.group[t] == k as u32) {
                    assert!(m.triangle(t).contains(&(c as usize)), "{}: triangle {t}", m.name);
                }
            }
        }
    }

    #[test]
    fn every_member_agrees_with_its_lead_and_faces_that_disagree_stay_apart() {
        let m = uv_sphere(32).unwrap();
        let g = FaceGroups::coplanar(&m);
        for t in 0..m.triangle_count() {
            let lead = g.lead_of(t).unwrap();
            let (a, b) = (m.face_normal(t).unwrap(), m.face_normal(lead).unwrap());
            assert!(a.cross(b).length() <= COPLANAR_RAD && a.dot(b) > 0.0, "triangle {t}");
        }
        // A cube: its two triangles a face group, no more.
        let c = cube();
        let g = FaceGroups::coplanar(&c);
        assert_eq!(g.len(), 6);
        assert!(g.provoking_corners(c.positions.len()).iter().all(|&v| v != NONE));
        // Alone, every kept face is its own group.
        assert_eq!(FaceGroups::singles(&m).len(), m.triangle_count());
    }

    #[test]
    fn augmenting_paths_find_the_corner_greedy_order_misses() {
        // Two groups: the first could take vertex 0 or 1, the second only 0. Greedily the
        // first takes 0; the path moves it to 1.
        let g = FaceGroups {
            group: vec![0, 1],
            lead: vec![0, 1],
            corners: vec![[0, 1, NONE], [0, NONE, NONE]],
        };
        assert_eq!(g.provoking_corners(2), vec![1, 0]);
    }

    /// Row by row, lavapipe's cache shaded every vertex of a large sphere twice; in tiles
    /// (the default) about 0.62 per triangle, as `mesh/procedural.rs` says.
    #[test]
    fn tiles_shade_a_third_of_what_rows_did() {
        use crate::mesh::{uv_sphere_in, GridOrder};
        for stacks in [128, 256] {
            let per_triangle = |order| {
                let m = uv_sphere_in(stacks, order).unwrap();
                shaded_vertices(&m.indices) as f64 / m.triangle_count() as f64
            };
            let (rows, tiles) = (per_triangle(GridOrder::Rows), per_triangle(GridOrder::Tiles));
            assert!(rows > 1.9, "{stacks} stacks in rows: {rows:.3} per triangle");
            assert!(tiles < 0.64, "{stacks} stacks in tiles: {tiles:.3} per triangle");
        }
    }

    #[test]
    fn shaded_vertices_counts_the_misses_of_lavapipes_cache() {
        // Reused within a segment: shaded once.
        assert_eq!(shaded_vertices(&[0, 1, 2, 2, 1, 3]), 4);
        // 256 apart: the same slot, so each evicts the other.
        assert_eq!(shaded_vertices(&[0, 256, 1, 0, 256, 1]), 5);
        // A new segment starts empty.
        let long: Vec<u32> = (0..1023).map(|k| k % 3).chain([0, 1, 2]).collect();
        assert_eq!(shaded_vertices(&long), 6);
    }
}
