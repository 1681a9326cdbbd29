//! Tangents for normal maps, generated with MikkTSpace where a file gives none (the glTF
//! specification asks for MikkTSpace, so a normal map baked against it is read as baked).
//!
//! A map's +Y is up in the image, and glTF's v runs down it (its origin is the top left), so
//! the bitangent points toward decreasing v. MikkTSpace's bitangent follows increasing v (the
//! OpenGL convention, origin at the bottom left), so it is given (u, 1 − v): the tangent is
//! the same and w the glTF one, as exporters write TANGENT.
//!
//! MikkTSpace answers per face corner. Corners of one vertex whose tangents differ (a UV
//! mirror seam, a hard tangent edge) get a vertex each, so the indexed mesh carries exactly
//! the corners' tangents; corners that agree keep sharing their vertex.

use bevy_mikktspace::{Geometry, TangentSpace};

use super::Mesh;

/// Whether `t` is a tangent the shaders can use: finite, unit xyz (within 1e-3), w = ±1.
pub(super) fn usable(t: [f32; 4]) -> bool {
    let len = (t[0] as f64).hypot(t[1] as f64).hypot(t[2] as f64);
    t.iter().all(|c| c.is_finite()) && (len - 1.0).abs() <= 1e-3 && t[3].abs() == 1.0
}

/// The mesh as MikkTSpace reads it, and the tangent it writes at each corner.
struct Corners<'a> {
    mesh: &'a Mesh,
    uv: &'a [[f32; 2]],
    out: Vec<Option<[f32; 4]>>,
}

impl Corners<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.mesh.indices[3 * face + vert] as usize
    }
}

impl Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.triangle_count()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.vertex(face, vert)]
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.normals[self.vertex(face, vert)]
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        let [u, v] = self.uv[self.vertex(face, vert)];
        [u, 1.0 - v]
    }

    fn set_tangent(&mut self, tangent_space: Option<TangentSpace>, face: usize, vert: usize) {
        self.out[3 * face + vert] = tangent_space.map(|t| t.tangent_encoded());
    }
}

/// A unit vector perpendicular to unit `n`: the tangent of a corner MikkTSpace could give
/// none (a face degenerate in positions or in UV with no neighbour to borrow from).
fn perpendicular(n: [f32; 3]) -> [f32; 4] {
    let n = glam::Vec3::from_array(n);
    let t = n.any_orthonormal_vector();
    [t.x, t.y, t.z, 1.0]
}

/// Whether two corners' tangents are the same to the precision a vertex stores.
fn same(a: [f32; 4], b: [f32; 4]) -> bool {
    a[3] == b[3] && (0..3).all(|k| (a[k] - b[k]).abs() <= 1e-5)
}

impl Mesh {
    /// Fills [`Mesh::tangents`] from the texture coordinates by MikkTSpace, splitting a vertex
    /// where its corners' tangents differ. Returns `false`, changing nothing, where the mesh
    /// has no texture coordinates. Every tangent is then unit length, with w = ±1.
    pub fn generate_tangents(&mut self) -> bool {
        let Some(uv) = self.texcoords.as_ref() else {
            return false;
        };
        let mut corners = Corners {
            mesh: self,
            uv,
            out: vec![None; self.indices.len()],
        };
        // An error means no face could be processed: every corner then takes the fallback.
        let _ = bevy_mikktspace::generate_tangents(&mut corners);
        let out = corners.out;
        let n = self.positions.len();
        let mut tangents: Vec<[f32; 4]> = vec![[0.0; 4]; n];
        // Per original vertex, the vertices (itself first, then copies) and their tangents.
        let mut copies: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (c, t) in out.into_iter().enumerate() {
            let v = self.indices[c] as usize;
            let t = t
                .filter(|t| usable(*t))
                .unwrap_or_else(|| perpendicular(self.normals[v]));
            let found = copies[v].iter().copied().find(|&i| same(tangents[i as usize], t));
            self.indices[c] = match found {
                Some(i) => i,
                None if copies[v].is_empty() => {
                    tangents[v] = t;
                    copies[v].push(v as u32);
                    v as u32
                }
                None => {
                    let i = self.positions.len() as u32;
                    self.positions.push(self.positions[v]);
                    self.normals.push(self.normals[v]);
                    if let Some(uv) = &mut self.texcoords {
                        uv.push(uv[v]);
                    }
                    if let Some(colors) = &mut self.colors {
                        colors.push(colors[v]);
                    }
                    if let Some(skin) = &mut self.skin {
                        skin.push(skin[v]);
                    }
                    if let Some(morphs) = &mut self.morphs {
                        morphs.push(morphs[v]);
                    }
                    tangents.push(t);
                    copies[v].push(i);
                    i
                }
            };
        }
        // A vertex no triangle uses keeps a tangent all the same (every vertex has one).
        for (v, c) in copies.iter().enumerate() {
            if c.is_empty() {
                tangents[v] = perpendicular(self.normals[v]);
            }
        }
        self.tangents = Some(tangents);
        self.known_closure = None;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quad in z = 0 facing +Z, its u along +x and v along +y: every tangent is +x, and the
    /// bitangent, toward decreasing v (up in the image), is −y = −(N × T): w = −1. Mirrored in
    /// u (u along −x), T = −x and N × T = −y is toward decreasing v: w = 1. Mirrored in v alone
    /// (v down +y, as glTF's images are usually mapped), T = +x and N × T = +y: w = 1.
    #[test]
    fn a_quad_gets_the_direction_of_increasing_u_and_the_bitangents_sign() {
        let quad = |uv: [[f32; 2]; 4]| {
            let mut m = Mesh::from_arrays(
                "quad".into(),
                vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
                vec![0, 1, 2, 0, 2, 3],
                None,
                Some(uv.to_vec()),
            );
            assert!(m.generate_tangents());
            m.validate().unwrap();
            m.tangents.unwrap()
        };
        let close = |a: [f32; 4], b: [f32; 4]| (0..4).all(|k| (a[k] - b[k]).abs() < 1e-5);
        for t in quad([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) {
            assert!(close(t, [1.0, 0.0, 0.0, -1.0]), "{t:?}");
        }
        for t in quad([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0], [1.0, 1.0]]) {
            assert!(close(t, [-1.0, 0.0, 0.0, 1.0]), "u mirrored: {t:?}");
        }
        for t in quad([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]) {
            assert!(close(t, [1.0, 0.0, 0.0, 1.0]), "v mirrored: {t:?}");
        }
    }

    /// Two quads sharing an edge, the second mirrored in u (a mirror seam): the shared
    /// vertices are split, each side keeping its own tangent, and no other vertex is.
    #[test]
    fn a_mirror_seam_splits_the_vertices_on_it_and_no_others() {
        let positions = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
        ];
        // u runs 0 → 1 over the first quad and back 1 → 0 over the second.
        let uv = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [0.0, 1.0]];
        let indices = vec![0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 2];
        let mut m = Mesh::from_arrays("seam".into(), positions, indices, None, Some(uv));
        assert!(m.generate_tangents());
        m.validate().unwrap();
        assert_eq!(m.positions.len(), 8, "the two seam vertices are split");
        let t = m.tangents.as_ref().unwrap();
        for (k, tri) in m.indices.chunks_exact(3).enumerate() {
            let want = if k < 2 { 1.0 } else { -1.0 };
            for &i in tri {
                assert!((t[i as usize][0] - want).abs() < 1e-5, "face {k}: {:?}", t[i as usize]);
            }
        }
    }
}
