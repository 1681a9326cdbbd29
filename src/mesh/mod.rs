//! Triangle meshes: the in-memory form, normals, and where meshes come from.
//!
//! Design: a [`Mesh`] holds exactly what the GPU will receive — f32 positions, unit normals,
//! optional texture coordinates, and a triangle index list — so the CPU reference and the
//! tests see the same geometry as the shaders. Derived quantities (face normals, bounds) are
//! computed in f64 from those f32 values.
//!
//! Invariants, checked by [`Mesh::validate`]: at least one triangle; every index in range;
//! every position finite; every normal finite and unit length (within 1e-3); every colour
//! finite and non-negative.

mod adjacency;
mod deform;
mod obj;
mod procedural;
mod tangents;
mod topology;

pub use adjacency::{edges, Adjacency, Edge, Traversal};
pub use deform::{Displacement, Influence, MAX_JOINTS, MAX_MORPH_TARGETS};
pub use obj::{load_obj, LoadedObj, ObjMaterial, ObjOptions, REORDER_FROM_TRIANGLES};
pub use procedural::{cube, plane, torus, uv_sphere, TORUS_MAJOR, TORUS_MINOR};
pub use topology::{closure, closure_of, Closure, KnownClosure};

use glam::DVec3;

use crate::{Error, Result};

/// How much a level of detail's normals count against its positions in
/// [`Mesh::simplified`]: a normal turned by δ (radians, for small δ) weighs as a surface
/// moved by 0.5·δ of the mesh's extent, so at a target of 1/1024 normals turn by about a
/// tenth of a degree at most. The shading then follows the target on scanned meshes too,
/// where a weight ten times smaller let the levels err far more than the smooth meshes the
/// model is calibrated on (`ashade-lab budget`).
pub const LOD_NORMAL_WEIGHT: f32 = 0.5;

/// A triangle mesh as uploaded to the GPU.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Where it came from, for messages.
    pub name: String,
    /// Vertex positions in object space.
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals, one per position.
    pub normals: Vec<[f32; 3]>,
    /// Texture coordinates, one per position, when the mesh has them.
    pub texcoords: Option<Vec<[f32; 2]>>,
    /// Linear RGB per position that multiplies the material's c_r (glTF's `COLOR_0`), when
    /// the mesh has them.
    pub colors: Option<Vec<[f32; 3]>>,
    /// Tangents for a normal map, one per position, when the mesh has them: xyz the unit
    /// direction of increasing u, w = ±1 the bitangent's sign, B = w (N × T) (glTF's
    /// `TANGENT`, or [`Mesh::generate_tangents`]).
    pub tangents: Option<Vec<[f32; 4]>>,
    /// The joints that move each position and their weights, when the mesh is skinned
    /// (glTF's `JOINTS_0` and `WEIGHTS_0`; see [`Mesh::posed`]).
    pub skin: Option<Vec<Influence>>,
    /// Per position, its morph targets' displacements, when the mesh's morph weights change
    /// while it is drawn (an animated glTF `weights` channel; see [`Mesh::posed`]). Weights
    /// that never change are applied when the mesh is read instead.
    pub morphs: Option<Vec<Displacement>>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
    /// How the mesh closes, where whoever built it knows (the procedural meshes, by
    /// construction, which a test checks against [`closure`]); `None`: analysed when needed.
    /// The claim holds only for the positions and indices it was made for: after any edit
    /// it is ignored and the mesh analysed again.
    pub known_closure: Option<KnownClosure>,
}

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// The three vertex indices of triangle `t`.
    pub fn triangle(&self, t: usize) -> [usize; 3] {
        let i = &self.indices[3 * t..3 * t + 3];
        [i[0] as usize, i[1] as usize, i[2] as usize]
    }

    /// Position `i` in f64.
    pub fn position(&self, i: usize) -> DVec3 {
        let p = self.positions[i];
        DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    }

    /// The unit normal of triangle `t` by the right-hand rule (counter-clockwise front), or
    /// `None` when the triangle is degenerate (zero area, collinear or repeated vertices).
    pub fn face_normal(&self, t: usize) -> Option<DVec3> {
        let [a, b, c] = self.triangle(t).map(|i| self.position(i));
        face_normal(a, b, c)
    }

    /// A mesh of these arrays (unchecked: see [`Mesh::validate`]), its normals `normals` where
    /// given and usable (normalised), else averaged over the faces at each vertex's position,
    /// vertices at one position counted as one (as for an OBJ), so a texture seam does not
    /// split them. `normals`, where given, has one per position.
    pub fn from_arrays(
        name: String,
        positions: Vec<[f32; 3]>,
        indices: Vec<u32>,
        normals: Option<Vec<[f32; 3]>>,
        texcoords: Option<Vec<[f32; 2]>>,
    ) -> Mesh {
        let mut first_at = std::collections::HashMap::new();
        let same_point: Vec<usize> = (positions.iter().enumerate())
            .map(|(i, p)| *first_at.entry(p.map(|c| (c + 0.0).to_bits())).or_insert(i))
            .collect();
        let averaged = vertex_normals(&positions, &indices, &same_point);
        let normals = match normals {
            Some(given) => given_or_averaged(&given, &averaged),
            None => averaged,
        };
        Mesh {
            name,
            positions,
            normals,
            texcoords,
            colors: None,
            tangents: None,
            skin: None,
            morphs: None,
            indices,
            known_closure: None,
        }
    }

    /// The centroid of triangle `t`.
    pub fn face_centroid(&self, t: usize) -> DVec3 {
        let [a, b, c] = self.triangle(t).map(|i| self.position(i));
        (a + b + c) / 3.0
    }

    /// Axis-aligned bounds (min, max) of the positions used by triangles.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        // Each used vertex once, in f32 (widening to f64 keeps the order, so the result is
        // the same as comparing in f64).
        let mut used = vec![false; self.positions.len()];
        for &i in &self.indices {
            used[i as usize] = true;
        }
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for (p, _) in self.positions.iter().zip(&used).filter(|(_, &u)| u) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let wide = |v: [f32; 3]| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
        (wide(lo), wide(hi))
    }

    /// Reorders triangles for the post-transform vertex cache and vertices for fetch locality
    /// (meshoptimizer), dropping vertices no triangle uses. The triangles and their corners are
    /// unchanged, so every image is too; only the order differs.
    pub fn optimize(&mut self) {
        // The same surface, reordered: a claim about its closure still holds.
        let known = self.known_closure.and_then(|k| k.of(self));
        self.indices = meshopt::optimize_vertex_cache(&self.indices, self.positions.len());
        self.renumber(known);
    }

    /// Renumbers the vertices in the order the triangles first use them, dropping those no
    /// triangle uses (what meshoptimizer's optimizeVertexFetchRemap computes; the Rust binding
    /// truncates that table when some vertex is unused, so it is built here). Triangles, their
    /// corners and their order are unchanged, so every image is too. Numbering by first use
    /// keeps the vertices a run of triangles shares close together in memory and in index
    /// value: lavapipe's draw module shades indexed vertices through a 256-entry cache
    /// addressed by index modulo 256, so two vertices 256 apart evict each other.
    pub fn number_by_first_use(&mut self) {
        let known = self.known_closure.and_then(|k| k.of(self));
        self.renumber(known);
    }

    /// [`Mesh::number_by_first_use`], carrying over `known` (the closure claimed before).
    fn renumber(&mut self, known: Option<Closure>) {
        let n = self.positions.len();
        let mut remap = vec![u32::MAX; n];
        let mut order: Vec<usize> = Vec::with_capacity(n);
        for &i in &self.indices {
            if remap[i as usize] == u32::MAX {
                remap[i as usize] = order.len() as u32;
                order.push(i as usize);
            }
        }
        self.positions = order.iter().map(|&i| self.positions[i]).collect();
        self.normals = order.iter().map(|&i| self.normals[i]).collect();
        self.texcoords = self.texcoords.as_ref().map(|t| order.iter().map(|&i| t[i]).collect());
        self.colors = self.colors.as_ref().map(|c| order.iter().map(|&i| c[i]).collect());
        self.tangents = self.tangents.as_ref().map(|t| order.iter().map(|&i| t[i]).collect());
        self.skin = self.skin.as_ref().map(|s| order.iter().map(|&i| s[i]).collect());
        self.morphs = self.morphs.as_ref().map(|m| order.iter().map(|&i| m[i]).collect());
        for i in &mut self.indices {
            *i = remap[*i as usize];
        }
        self.known_closure = known.map(|c| KnownClosure::claim(self, c));
    }

    /// A level of detail: as few triangles as meshoptimizer's simplifier can keep while no
    /// surface point moves more than `target_error` times the mesh's extent, with the open
    /// boundary locked in place and texture seams kept (the simplifier collapses along a seam,
    /// never across it). The vertex normals count too, weighted by [`LOD_NORMAL_WEIGHT`]: a
    /// collapse that would turn a normal by δ costs that weight times δ of the error, so a
    /// large flat triangle cannot inherit a normal averaged over a crease (what a position-only
    /// simplifier does to a CAD part like fandisk) and a scan keeps the bumps its highlights
    /// show. Returns the mesh, compacted and reordered,
    /// and the error reached (same units). Vertex normals are the original vertices'.
    pub fn simplified(&self, target_error: f32) -> (Mesh, f32) {
        let mut reached = 0.0f32;
        let normals: Vec<f32> = self.normals.iter().flatten().copied().collect();
        let unlocked = vec![false; self.positions.len()];
        let indices = meshopt::simplify_with_attributes_and_locks_decoder(
            &self.indices,
            &self.positions,
            &normals,
            &[LOD_NORMAL_WEIGHT; 3],
            std::mem::size_of::<[f32; 3]>(),
            &unlocked,
            0,
            target_error,
            meshopt::SimplifyOptions::LockBorder,
            Some(&mut reached),
        );
        let mut lod = Mesh {
            name: format!("{} (LOD {target_error})", self.name),
            indices,
            // Collapses may pinch a closed surface: analysed again when needed.
            known_closure: None,
            ..self.clone()
        };
        lod.optimize();
        (lod, reached)
    }

    /// The same triangles with three vertices of their own each, sharing none: what a
    /// renderer that cannot share per-face data draws.
    pub fn unshared(&self) -> Mesh {
        let corners = || self.indices.iter().map(|&i| i as usize);
        Mesh {
            name: self.name.clone(),
            positions: corners().map(|i| self.positions[i]).collect(),
            normals: corners().map(|i| self.normals[i]).collect(),
            texcoords: self.texcoords.as_ref().map(|t| corners().map(|i| t[i]).collect()),
            colors: self.colors.as_ref().map(|c| corners().map(|i| c[i]).collect()),
            tangents: self.tangents.as_ref().map(|t| corners().map(|i| t[i]).collect()),
            skin: self.skin.as_ref().map(|s| corners().map(|i| s[i]).collect()),
            morphs: self.morphs.as_ref().map(|m| corners().map(|i| m[i]).collect()),
            indices: (0..self.indices.len() as u32).collect(),
            known_closure: None,
        }
    }

    /// A hash of everything the mesh is made of and carries: its name, every attribute's
    /// bits and every index. Meshes that hash alike are taken to be the same mesh (a claimed
    /// closure still holds, a cached level of detail may be reused).
    pub fn fingerprint(&self) -> u64 {
        use std::hash::Hasher;
        let mut h = rustc_hash::FxHasher::default();
        h.write(self.name.as_bytes());
        // Each attribute the mesh has, as its length and bytes (the optional ones where present).
        for (len, bytes) in [
            Some((self.positions.len(), bytemuck::cast_slice::<_, u8>(&self.positions))),
            Some((self.normals.len(), bytemuck::cast_slice(&self.normals))),
            Some((self.indices.len(), bytemuck::cast_slice(&self.indices))),
            self.texcoords.as_ref().map(|t| (t.len(), bytemuck::cast_slice(t))),
            self.colors.as_ref().map(|c| (c.len(), bytemuck::cast_slice(c))),
            self.tangents.as_ref().map(|t| (t.len(), bytemuck::cast_slice(t))),
            self.skin.as_ref().map(|s| (s.len(), bytemuck::cast_slice(s))),
            self.morphs.as_ref().map(|m| (m.len(), bytemuck::cast_slice(m))),
        ]
        .into_iter()
        .flatten()
        {
            h.write_usize(len);
            h.write(bytes);
        }
        h.finish()
    }

    /// Checks the invariants in the module docs.
    pub fn validate(&self) -> Result<()> {
        let err = |message: String| Error::Mesh {
            path: self.name.clone().into(),
            line: None,
            message,
        };
        if self.indices.is_empty() {
            return Err(err("nothing to render: the mesh has no faces".into()));
        }
        if !self.indices.len().is_multiple_of(3) {
            return Err(err(format!(
                "{} indices is not a whole number of triangles",
                self.indices.len()
            )));
        }
        let n = self.positions.len();
        if self.normals.len() != n
            || self.texcoords.as_ref().is_some_and(|t| t.len() != n)
            || self.colors.as_ref().is_some_and(|c| c.len() != n)
            || self.tangents.as_ref().is_some_and(|t| t.len() != n)
            || self.skin.as_ref().is_some_and(|s| s.len() != n)
            || self.morphs.as_ref().is_some_and(|m| m.len() != n)
        {
            return Err(err("attribute arrays differ in length".into()));
        }
        if let Some(&bad) = self.indices.iter().find(|&&i| i as usize >= n) {
            return Err(err(format!("index {bad} is past the {n} vertices")));
        }
        if let Some(i) = self.positions.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(err(format!(
                "vertex {i} has a non-finite position {:?}",
                self.positions[i]
            )));
        }
        for (i, nrm) in self.normals.iter().enumerate() {
            let len = nrm.iter().map(|c| (*c as f64) * (*c as f64)).sum::<f64>().sqrt();
            if !len.is_finite() || (len - 1.0).abs() > 1e-3 {
                return Err(err(format!("vertex {i} has a normal of length {len}, not 1")));
            }
        }
        if let Some(t) = &self.texcoords {
            if let Some(i) = t.iter().position(|c| c.iter().any(|x| !x.is_finite())) {
                return Err(err(format!("vertex {i} has a non-finite texture coordinate")));
            }
        }
        if let Some(c) = &self.colors {
            if let Some(i) = c.iter().position(|c| c.iter().any(|x| !(x.is_finite() && *x >= 0.0))) {
                return Err(err(format!("vertex {i} has a colour {:?} outside [0, ∞)", c[i])));
            }
        }
        if let Some(t) = &self.tangents {
            if let Some(i) = t.iter().position(|t| !tangents::usable(*t)) {
                let message = format!("vertex {i} has a tangent {:?}: not unit xyz with w = ±1", t[i]);
                return Err(err(message));
            }
        }
        if let Some(m) = &self.morphs {
            if let Some(i) = m
                .iter()
                .position(|m| !m.position.iter().chain(&m.normal).flatten().all(|c| c.is_finite()))
            {
                return Err(err(format!("vertex {i} has a non-finite morph target displacement")));
            }
        }
        if let Some(s) = &self.skin {
            if let Some(i) = s.iter().position(|s| !s.usable()) {
                let message = format!(
                    "vertex {i} has skin weights {:?}: not finite, non-negative and summing to 1",
                    s[i].weights
                );
                return Err(err(message));
            }
        }
        Ok(())
    }
}

/// Unit normal of the triangle (a, b, c), or `None` when it has (numerically) no area.
pub fn face_normal(a: DVec3, b: DVec3, c: DVec3) -> Option<DVec3> {
    let n = (b - a).cross(c - a);
    let len = n.length();
    // Relative to the edge lengths, so tiny but well-shaped triangles still count.
    let scale = (b - a).length_squared().max((c - a).length_squared());
    (len > 1e-12 * scale && len.is_finite()).then(|| n / len)
}

/// Normals a file gives, each normalised, where they are usable; a zero or non-finite one is
/// replaced by the averaged normal at its vertex (`averaged`, from [`vertex_normals`]).
pub fn given_or_averaged(given: &[[f32; 3]], averaged: &[[f32; 3]]) -> Vec<[f32; 3]> {
    given
        .iter()
        .zip(averaged)
        .map(|(g, a)| {
            let len = g.iter().map(|c| c * c).sum::<f32>().sqrt();
            if len.is_finite() && len > 1e-6 {
                g.map(|c| c / len)
            } else {
                *a
            }
        })
        .collect()
}

/// Vertex normals as the lecture defines them: the normalised average of the unit normals of
/// the triangles that share each vertex. `same_point[i]` names the vertex whose position `i`
/// shares (so texture seams do not split normals); degenerate triangles contribute nothing.
/// A vertex with no usable triangle, or whose neighbours cancel, gets the normal of the first
/// triangle that uses it, else +Z, so the result is always unit length.
pub fn vertex_normals(positions: &[[f32; 3]], indices: &[u32], same_point: &[usize]) -> Vec<[f32; 3]> {
    let p = |i: u32| {
        let v = positions[i as usize];
        DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
    };
    let mut sum = vec![DVec3::ZERO; positions.len()];
    let mut first: Vec<Option<DVec3>> = vec![None; positions.len()];
    for tri in indices.chunks_exact(3) {
        if let Some(n) = face_normal(p(tri[0]), p(tri[1]), p(tri[2])) {
            for &i in tri {
                let k = same_point[i as usize];
                sum[k] += n;
                first[k].get_or_insert(n);
            }
        }
    }
    (0..positions.len())
        .map(|i| {
            let k = same_point[i];
            let n = sum[k].try_normalize().or(first[k]).unwrap_or(DVec3::Z);
            [n.x as f32, n.y as f32, n.z as f32]
        })
        .collect()
}

/// The eight corners of the box `lo..hi`: corner k takes `hi` on x, y, z where bit 0, 1, 2 of
/// k is set.
pub(crate) fn box_corners(lo: DVec3, hi: DVec3) -> [DVec3; 8] {
    std::array::from_fn(|k| DVec3::select(glam::BVec3::new(k & 1 != 0, k & 2 != 0, k & 4 != 0), hi, lo))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kept shared with the reference on purpose (a loader's averaged normals are the mesh's
    /// input to both), so checked here against values worked out by hand.
    #[test]
    fn vertex_normals_are_the_normalised_average_of_the_face_normals() {
        // A roof: two unit right triangles meeting at 90° along the ridge x = 0, z = 1.
        // The left face's normal is (-1, 0, 1)/√2 and the right's (1, 0, 1)/√2, so a ridge
        // vertex gets their normalised sum (0, 0, 1), and an eave vertex its own face's.
        let positions = vec![
            [0.0, 0.0, 1.0],  // 0 ridge
            [0.0, 1.0, 1.0],  // 1 ridge
            [-1.0, 0.0, 0.0], // 2 left eave
            [1.0, 0.0, 0.0],  // 3 right eave
            [0.0, 0.0, 1.0],  // 4 ridge again: a texture-seam copy of 0
        ];
        let indices = vec![0, 1, 2, 4, 3, 1];
        let same_point = vec![0, 1, 2, 3, 0];
        let n = vertex_normals(&positions, &indices, &same_point);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let close = |a: [f32; 3], b: [f32; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-6);
        for (i, want) in [(0, [0.0, 0.0, 1.0]), (1, [0.0, 0.0, 1.0]), (4, [0.0, 0.0, 1.0])] {
            assert!(close(n[i], want), "ridge vertex {i}: {:?}", n[i]);
        }
        assert!(close(n[2], [-h, 0.0, h]), "left eave {:?}", n[2]);
        assert!(close(n[3], [h, 0.0, h]), "right eave {:?}", n[3]);
        // Opposite faces cancel: the vertex takes its first face's normal, still unit length.
        let flat = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let n = vertex_normals(&flat, &[0, 1, 2, 0, 2, 1], &[0, 1, 2]);
        assert!(close(n[0], [0.0, 0.0, 1.0]), "{:?}", n[0]);
    }

    #[test]
    fn face_centroid_and_normal_of_a_known_triangle() {
        let m = Mesh {
            name: "t".into(),
            positions: vec![[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 6.0, 0.0]],
            normals: vec![[0.0, 0.0, 1.0]; 3],
            texcoords: None,
            colors: None,
            tangents: None,
            skin: None,
            morphs: None,
            indices: vec![0, 1, 2],
            known_closure: None,
        };
        assert_eq!(m.face_centroid(0), DVec3::new(1.0, 2.0, 0.0));
        assert_eq!(m.face_normal(0), Some(DVec3::Z));
    }
}
