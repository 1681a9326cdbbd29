//! Meshes that move while drawn, as glTF deforms them: morph targets, p + Σ wₖ dₖ with the
//! weights of the moment, then linear blend skinning, each vertex moved by the weighted sum of
//! its joints' matrices, p' = Σ wᵢ Mᵢ p (where Mᵢ is a joint's world transform times its
//! inverse bind matrix). The GPU does both in the vertex shader; here they are done in f64 for
//! the reference and for what the CPU needs of a pose (its bounds).

use bytemuck::{Pod, Zeroable};
use glam::{DMat3, DMat4, DVec3, DVec4};

use super::Mesh;

/// The most joints a skin may have: the joint matrices' uniform array in `shaders/mesh.vert`
/// (256 mat4 are 16 KiB, the smallest `maxUniformBufferRange` Vulkan allows).
pub const MAX_JOINTS: usize = 256;

/// The most morph targets whose weights may change while a mesh is drawn: vertex attributes
/// 8 to 15 of `shaders/mesh.vert` (a position and a normal displacement each), within the 16
/// vertex attributes every Vulkan device has.
pub const MAX_MORPH_TARGETS: usize = 4;

/// One vertex's displacements by each morph target (zero past the mesh's targets).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Displacement {
    /// Per target, the position's displacement.
    pub position: [[f32; 3]; MAX_MORPH_TARGETS],
    /// Per target, the normal's.
    pub normal: [[f32; 3]; MAX_MORPH_TARGETS],
}

/// The four joints that move one vertex, and their weights (non-negative, summing to 1).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Influence {
    /// Indices into the skin's joints.
    pub joints: [u16; 4],
    /// Each joint's share.
    pub weights: [f32; 4],
}

impl Influence {
    /// The largest four of `pairs` (joint, weight), scaled to sum to 1; `None` when no weight
    /// is positive (or one is negative or non-finite).
    pub fn strongest(pairs: &[(u16, f32)]) -> Option<Influence> {
        if pairs.iter().any(|p| !(p.1.is_finite() && p.1 >= 0.0)) {
            return None;
        }
        let mut sorted = pairs.to_vec();
        sorted.sort_by(|a, b| b.1.total_cmp(&a.1));
        sorted.truncate(4);
        let sum: f32 = sorted.iter().map(|p| p.1).sum();
        if sum <= 0.0 {
            return None;
        }
        let mut out = Influence::default();
        for (k, (j, w)) in sorted.into_iter().enumerate() {
            out.joints[k] = j;
            out.weights[k] = w / sum;
        }
        Some(out)
    }

    /// Whether the weights are finite, non-negative and sum to 1 (within 1e-3).
    pub fn usable(&self) -> bool {
        let w = self.weights;
        w.iter().all(|x| x.is_finite() && *x >= 0.0) && (w.iter().sum::<f32>() - 1.0).abs() <= 1e-3
    }

    /// The blended matrix Σ wᵢ Mᵢ of `matrices`, in f64.
    pub fn blend(&self, matrices: &[DMat4]) -> DMat4 {
        let mut m = DMat4::ZERO;
        for (j, w) in self.joints.iter().zip(self.weights) {
            if w != 0.0 {
                m += matrices[*j as usize] * w as f64;
            }
        }
        m
    }
}

impl Mesh {
    /// The highest joint index any vertex uses with a non-zero weight, plus one (0 unskinned).
    pub fn joints_used(&self) -> usize {
        let used = self.skin.iter().flatten().flat_map(|s| {
            (s.joints.iter().zip(s.weights))
                .filter(|(_, w)| *w != 0.0)
                .map(|(j, _)| *j as usize + 1)
        });
        used.max().unwrap_or(0)
    }

    /// The mesh in a pose: morphed by `weights` where it has [`Mesh::morphs`] (normals by
    /// the weighted normal displacements, then normalised), then skinned by `matrices` where
    /// it has [`Mesh::skin`] (positions by the blended matrix, normals by its inverse
    /// transpose as its cofactor matrix, tangents by it, their sign flipped where it mirrors).
    /// In f64; what it lacks, or is not given, is left as it is.
    pub fn posed(&self, weights: Option<[f32; MAX_MORPH_TARGETS]>, matrices: Option<&[DMat4]>) -> Mesh {
        // What is applied is no longer carried; what is not given stays for later.
        let mut out = Mesh {
            name: self.name.clone(),
            skin: self.skin.clone().filter(|_| matrices.is_none()),
            morphs: self.morphs.clone().filter(|_| weights.is_none()),
            known_closure: None,
            ..self.clone()
        };
        let f3 = |v: DVec3| v.as_vec3().to_array();
        let d3 = |v: [f32; 3]| DVec3::from_array(v.map(f64::from));
        for i in 0..self.positions.len() {
            let (mut p, mut n) = (self.position(i), d3(self.normals[i]));
            if let (Some(w), Some(m)) = (weights, &self.morphs) {
                let m = &m[i];
                for ((dp, dn), w) in m.position.iter().zip(&m.normal).zip(w) {
                    p += d3(*dp) * w as f64;
                    n += d3(*dn) * w as f64;
                }
                n = n.normalize_or(d3(self.normals[i]));
            }
            if let (Some(matrices), Some(skin)) = (matrices, &self.skin) {
                let m = skin[i].blend(matrices);
                let l = DMat3::from_mat4(m);
                let det = l.determinant();
                p = m.transform_point3(p);
                // The inverse transpose up to a positive scale: the cofactor matrix signed by
                // the determinant, which a blend that flattens the surface (det 0) still has.
                let cofactor = DMat3::from_cols(
                    l.y_axis.cross(l.z_axis),
                    l.z_axis.cross(l.x_axis),
                    l.x_axis.cross(l.y_axis),
                );
                n = (cofactor * n * if det < 0.0 { -1.0 } else { 1.0 }).normalize_or(n);
                if let Some(t) = out.tangents.as_mut() {
                    let v = DVec4::from_array(t[i].map(f64::from));
                    let xyz = (l * v.truncate()).normalize_or(v.truncate());
                    let w = if det < 0.0 { -v.w } else { v.w };
                    t[i] = xyz.extend(w).as_vec4().to_array();
                }
            }
            out.positions[i] = f3(p);
            out.normals[i] = f3(n);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_strongest_four_weights_are_kept_and_scaled_to_one() {
        let pairs = [(0, 0.1), (1, 0.4), (2, 0.05), (3, 0.2), (4, 0.25)];
        let s = Influence::strongest(&pairs).unwrap();
        assert_eq!(s.joints, [1, 4, 3, 0]);
        assert!((s.weights[0] - 0.4 / 0.95).abs() < 1e-6 && s.usable());
        assert_eq!(Influence::strongest(&[(0, 0.0)]), None);
        assert_eq!(Influence::strongest(&[(0, -1.0), (1, 2.0)]), None);
    }

    #[test]
    fn a_pose_moves_each_vertex_by_its_blend() {
        let mut m = crate::mesh::cube();
        // Half the vertices follow joint 0, the others joint 1; those at x = 0 take both.
        m.skin = Some(
            m.positions
                .iter()
                .map(|p| {
                    let right = p[0] > 0.0;
                    Influence {
                        joints: [0, 1, 0, 0],
                        weights: if right {
                            [0.25, 0.75, 0.0, 0.0]
                        } else {
                            [1.0, 0.0, 0.0, 0.0]
                        },
                    }
                })
                .collect(),
        );
        let matrices = [
            DMat4::IDENTITY,
            DMat4::from_rotation_z(1.0) * DMat4::from_translation(DVec3::new(3.0, 0.0, 0.0)),
        ];
        let posed = m.posed(None, Some(&matrices));
        for (i, s) in m.skin.as_ref().unwrap().iter().enumerate() {
            let p = m.position(i);
            let want = matrices[0].transform_point3(p) * s.weights[0] as f64
                + matrices[1].transform_point3(p) * s.weights[1] as f64;
            assert!((posed.position(i) - want).length() < 1e-6, "vertex {i}");
        }
        assert!(posed.validate().is_ok());
    }

    #[test]
    fn morph_weights_add_their_targets_before_the_skin_moves_the_result() {
        let mut m = crate::mesh::cube();
        let mut d = Displacement::default();
        d.position[0] = [0.0, 1.0, 0.0];
        d.position[2] = [2.0, 0.0, 0.0];
        m.morphs = Some(vec![d; m.positions.len()]);
        m.skin = Some(vec![
            Influence {
                joints: [0; 4],
                weights: [1.0, 0.0, 0.0, 0.0]
            };
            m.positions.len()
        ]);
        let shift = [DMat4::from_translation(DVec3::new(0.0, 0.0, 5.0))];
        let posed = m.posed(Some([0.5, 9.0, 0.25, 0.0]), Some(&shift));
        let want = m.position(0) + DVec3::new(0.5, 0.5, 5.0);
        assert!((posed.position(0) - want).length() < 1e-6, "{}", posed.position(0));
        assert_eq!(
            m.posed(None, None).positions,
            m.positions,
            "nothing given: the rest shape"
        );
    }
}
