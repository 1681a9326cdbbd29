//! Linear blend skinning: each vertex moved by the weighted sum of its joints' matrices,
//! p' = Σ wᵢ Mᵢ p (glTF's skins, where Mᵢ is a joint's world transform times its inverse bind
//! matrix). The GPU does this in the vertex shader; here it is done in f64 for the reference
//! and for what the CPU needs of a pose (its bounds).

use bytemuck::{Pod, Zeroable};
use glam::{DMat3, DMat4, DVec3, DVec4};

use super::Mesh;

/// The most joints a skin may have: the joint matrices' uniform array in `shaders/mesh.vert`
/// (256 mat4 are 16 KiB, the smallest `maxUniformBufferRange` Vulkan allows).
pub const MAX_JOINTS: usize = 256;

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

    /// The mesh in the pose `matrices` give its joints, skinned in f64: positions by the
    /// blended matrix, normals by its inverse transpose (as its cofactor matrix), tangents by it (their sign flipped
    /// where it mirrors). Without a skin, the mesh itself.
    pub fn posed(&self, matrices: &[DMat4]) -> Mesh {
        let Some(skin) = &self.skin else {
            return self.clone();
        };
        let mut out = Mesh {
            name: self.name.clone(),
            skin: None,
            known_closure: None,
            ..self.clone()
        };
        let f3 = |v: DVec3| v.as_vec3().to_array();
        for (i, s) in skin.iter().enumerate() {
            let m = s.blend(matrices);
            let l = DMat3::from_mat4(m);
            let det = l.determinant();
            out.positions[i] = f3(m.transform_point3(self.position(i)));
            let n = DVec3::from_array(self.normals[i].map(f64::from));
            // The inverse transpose up to a positive scale: the cofactor matrix signed by the
            // determinant, which a blend that flattens the surface (det 0) still has.
            let cofactor = DMat3::from_cols(
                l.y_axis.cross(l.z_axis),
                l.z_axis.cross(l.x_axis),
                l.x_axis.cross(l.y_axis),
            );
            let normal = (cofactor * n * if det < 0.0 { -1.0 } else { 1.0 }).normalize_or(n);
            out.normals[i] = f3(normal);
            if let Some(t) = out.tangents.as_mut() {
                let v = DVec4::from_array(t[i].map(f64::from));
                let xyz = (l * v.truncate()).normalize_or(v.truncate());
                let w = if det < 0.0 { -v.w } else { v.w };
                t[i] = xyz.extend(w).as_vec4().to_array();
            }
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
        let posed = m.posed(&matrices);
        for (i, s) in m.skin.as_ref().unwrap().iter().enumerate() {
            let p = m.position(i);
            let want = matrices[0].transform_point3(p) * s.weights[0] as f64
                + matrices[1].transform_point3(p) * s.weights[1] as f64;
            assert!((posed.position(i) - want).length() < 1e-6, "vertex {i}");
        }
        assert!(posed.validate().is_ok());
    }
}
