//! The reference's own geometry, computed from the scene's raw numbers (the object's
//! transform, the camera's eye, target, up, field of view and planes, the mesh's positions and
//! indices) with none of the GPU path's preparation code.
//!
//! Each piece is written another way than its counterpart on purpose, so that one mistake is
//! unlikely to be made twice:
//! - the normal matrix from cofactors (cross products of the columns), not an inverse;
//! - points projected through dot products with the camera's basis, not a matrix;
//! - face normals and centroids from the corners here;
//! - silhouette adjacency from its own map of welded positions.

use std::collections::HashMap;

use glam::{DMat3, DMat4, DVec3, DVec4};

use crate::mesh::Mesh;
use crate::scene::Camera;

/// The inverse-transpose of the linear part of `m`, as its cofactor matrix over the
/// determinant: column i is the cross product of the other two columns, so that
/// `cofactor(m)ᵀ · m = det(m) · I`. `None` when `m` is singular.
pub(super) fn normal_matrix(m: &DMat4) -> Option<DMat3> {
    let [a, b, c] = [m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate()];
    let det = a.dot(b.cross(c));
    let scale = a.length() * b.length() * c.length();
    // NaN compares false: a non-finite determinant is singular too.
    let invertible = det.is_finite() && det.abs() > 1e-12 * scale;
    invertible.then(|| DMat3::from_cols(b.cross(c) / det, c.cross(a) / det, a.cross(b) / det))
}

/// The unit normal of triangle (a, b, c) by the right-hand rule, or `None` when it has no
/// area to speak of (twice its area below 1e-12 of its longest edge squared).
pub(super) fn face_normal(a: DVec3, b: DVec3, c: DVec3) -> Option<DVec3> {
    let n = (b - a).cross(c - a);
    let longest = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    let len = n.length();
    (len.is_finite() && len > 1e-12 * longest).then(|| n / len)
}

/// The corners of triangle `t` of `mesh` in object space.
pub(super) fn corners(mesh: &Mesh, t: usize) -> [DVec3; 3] {
    let i = &mesh.indices[3 * t..3 * t + 3];
    i.iter()
        .map(|&k| {
            let p = mesh.positions[k as usize];
            DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
        })
        .collect::<Vec<_>>()
        .try_into()
        .unwrap_or([DVec3::ZERO; 3])
}

/// The camera as the reference sees it: its orthonormal basis from eye, target and up, and
/// the reversed-Z projection, y down, of the Vulkan convention, perspective or orthographic.
#[derive(Clone, Copy, Debug)]
pub(super) struct View {
    eye: DVec3,
    right: DVec3,
    up: DVec3,
    /// Toward the eye from the target (the view looks down −back).
    back: DVec3,
    aspect: f64,
    near: f64,
    far: f64,
    /// The half-height of an orthographic view.
    half: f64,
    /// A perspective view's lens, (fx / w, fy / h, cx / w, cy / h) ([`Camera::lens`]).
    lens: [f64; 4],
    ortho: bool,
}

impl View {
    pub(super) fn new(camera: &Camera, width: u32, height: u32) -> View {
        let back = (camera.eye - camera.target).normalize();
        let right = camera.up.cross(back).normalize();
        let up = back.cross(right);
        View {
            eye: camera.eye,
            right,
            up,
            back,
            aspect: width as f64 / height as f64,
            near: camera.near,
            far: camera.far,
            half: camera.ortho.unwrap_or(1.0),
            lens: camera.lens(width as f64 / height as f64),
            ortho: camera.ortho.is_some(),
        }
    }

    /// Where `transform` puts object point `p`, relative to the eye. The translation and the
    /// eye are subtracted first, so a scene far from the origin (1e7) keeps its precision:
    /// forming the world point first would round it at 1e7's spacing.
    pub(super) fn relative(&self, transform: &DMat4, p: DVec3) -> DVec3 {
        transform.transform_vector3(p) + (transform.w_axis.truncate() - self.eye)
    }

    /// Clip coordinates of the point `d` away from the eye: x right, y down, and depth 1 at
    /// the near plane. Perspective: w is the distance in front and z/w = near/distance, or for
    /// a finite far plane the affine map that is 1 at near and 0 at far. Orthographic: w = 1
    /// and z that affine map.
    pub(super) fn clip(&self, d: DVec3) -> DVec4 {
        let (x, y, z) = (d.dot(self.right), d.dot(self.up), d.dot(self.back));
        let ahead = -z;
        let affine = |w: f64| w * (self.far - ahead) / (self.far - self.near);
        if self.ortho {
            return DVec4::new(x / (self.half * self.aspect), -y / self.half, affine(1.0), 1.0);
        }
        let depth = if self.far.is_infinite() {
            self.near
        } else {
            affine(self.near)
        };
        let [fx, fy, cx, cy] = self.lens;
        let shift = |c: f64| (2.0 * c - 1.0) * ahead;
        DVec4::new(2.0 * fx * x + shift(cx), -2.0 * fy * y + shift(cy), depth, ahead)
    }

    /// The world ray (origin, unit direction) through image point (x, y) in pixels (centres
    /// at +0.5).
    pub(super) fn ray(&self, x: f64, y: f64, width: u32, height: u32) -> (DVec3, DVec3) {
        if self.ortho {
            let sx = (2.0 * x / width as f64 - 1.0) * self.half * self.aspect;
            let sy = (1.0 - 2.0 * y / height as f64) * self.half;
            (self.eye + self.right * sx + self.up * sy, -self.back)
        } else {
            let [fx, fy, cx, cy] = self.lens;
            let (sx, sy) = ((x / width as f64 - cx) / fx, (cy - y / height as f64) / fy);
            (self.eye, (self.right * sx + self.up * sy - self.back).normalize())
        }
    }

    /// `d` (relative to the eye) pulled 1% of its depth toward the eye, as edge.vert pulls
    /// silhouette lines: along its ray for a perspective view, along the view axis for an
    /// orthographic one.
    pub(super) fn pulled(&self, d: DVec3) -> DVec3 {
        if self.ortho {
            d + self.back * (1e-2 * -d.dot(self.back))
        } else {
            d * (1.0 - 1e-2)
        }
    }
}

/// An edge for the silhouette test: its end points and the normals of the faces on either
/// side (one face: a boundary edge, always drawn).
#[derive(Clone, Copy, Debug)]
pub(super) struct Edge {
    pub a: DVec3,
    pub b: DVec3,
    pub n0: DVec3,
    pub n1: Option<DVec3>,
}

impl Edge {
    /// (e·n0)(e·n1) ≤ 0 with e toward `eye` (object space, homogeneous as
    /// [`crate::scene::Camera::eye_vector`]) from the edge's midpoint.
    pub(super) fn is_silhouette(&self, eye: DVec4) -> bool {
        let e = eye.truncate() - eye.w * (self.a + self.b) / 2.0;
        self.n1.is_none_or(|n1| e.dot(self.n0) * e.dot(n1) <= 0.0)
    }
}

/// The edges of `mesh` with the faces on each side, corners welded by exact position (so a
/// texture seam is not an edge). Degenerate faces take no part. An edge with more than two
/// faces pairs the first with each other one.
pub(super) fn edges(mesh: &Mesh) -> Vec<Edge> {
    let key = |p: DVec3| p.to_array().map(f64::to_bits);
    let mut faces: HashMap<([u64; 3], [u64; 3]), Vec<DVec3>> = HashMap::new();
    let mut order = Vec::new();
    for t in 0..mesh.indices.len() / 3 {
        let c = corners(mesh, t);
        let Some(n) = face_normal(c[0], c[1], c[2]) else {
            continue;
        };
        for k in 0..3 {
            let (p, q) = (c[k], c[(k + 1) % 3]);
            let (kp, kq) = (key(p), key(q));
            let id = if kp <= kq { (kp, kq) } else { (kq, kp) };
            let list = faces.entry(id).or_default();
            if list.is_empty() {
                order.push((id, p, q));
            }
            list.push(n);
        }
    }
    let mut out = Vec::new();
    for (id, a, b) in order {
        let ns = &faces[&id];
        if ns.len() == 1 {
            out.push(Edge {
                a,
                b,
                n0: ns[0],
                n1: None,
            });
        }
        out.extend(ns[1..].iter().map(|&n1| Edge {
            a,
            b,
            n0: ns[0],
            n1: Some(n1),
        }));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    #[test]
    fn the_cofactor_normal_matrix_undoes_the_transform_on_normals() {
        // A non-uniform scale with a rotation. (1, 1, 0) is a tangent of the plane with normal
        // (1, -1, 0): the transformed tangent and the normal-matrix image of the normal must
        // stay perpendicular.
        let m = DMat4::from_rotation_z(0.3) * DMat4::from_scale(DVec3::new(2.0, 0.5, 3.0));
        let nm = normal_matrix(&m).unwrap();
        let tangent = m.transform_vector3(DVec3::new(1.0, 1.0, 0.0));
        let normal = nm * DVec3::new(1.0, -1.0, 0.0);
        assert!(tangent.dot(normal).abs() < 1e-12);
        // For scale (2, 0.5, 3) alone the normal matrix is diag(1/2, 2, 1/3), by hand.
        let s = normal_matrix(&DMat4::from_scale(DVec3::new(2.0, 0.5, 3.0))).unwrap();
        assert!((s - DMat3::from_diagonal(DVec3::new(0.5, 2.0, 1.0 / 3.0))).abs_diff_eq(DMat3::ZERO, 1e-15));
        assert!(normal_matrix(&DMat4::from_scale(DVec3::new(1.0, 0.0, 1.0))).is_none());
    }

    #[test]
    fn the_view_puts_the_target_at_the_centre_and_depth_at_near_over_distance() {
        let mut s = Scene::lecture_sphere(4).unwrap();
        s.camera.eye = DVec3::new(0.0, 0.0, 4.0);
        s.camera.target = DVec3::ZERO;
        s.camera.up = DVec3::Y;
        s.camera.fov_y_deg = 90.0;
        s.camera.far = f64::INFINITY;
        let v = View::new(&s.camera, 200, 100);
        let at = |p: DVec3| v.clip(v.relative(&DMat4::IDENTITY, p));
        let c = at(DVec3::ZERO);
        assert_eq!((c.x, c.y, c.w), (0.0, 0.0, 4.0));
        assert!((c.z / c.w - s.camera.near / 4.0).abs() < 1e-15);
        // 90°: a point at height 4 at distance 4 is the top edge (y = -1 after the flip); at
        // aspect 2, x = 8 is the right edge.
        let top = at(DVec3::new(0.0, 4.0, 0.0));
        assert!((top.y / top.w + 1.0).abs() < 1e-12);
        let right = at(DVec3::new(8.0, 0.0, 0.0));
        assert!((right.x / right.w - 1.0).abs() < 1e-12);
        // The ray through the image centre looks at the target; through the top-left corner,
        // along (-tan·aspect, tan, -1).
        assert!((v.ray(100.0, 50.0, 200, 100).1 - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        let corner = v.ray(0.0, 0.0, 200, 100).1;
        assert!((corner - DVec3::new(-2.0, 1.0, -1.0).normalize()).length() < 1e-12);
    }

    #[test]
    fn a_closed_tetrahedron_has_six_paired_edges_and_an_open_one_boundaries() {
        let tet = Mesh {
            name: "tet".into(),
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
        let e = edges(&tet);
        assert_eq!(e.len(), 6);
        assert!(e.iter().all(|e| e.n1.is_some()));
        // Seen from far along +x+y+z only the slanted face is in front, and its three edges
        // lie between it and a back face: exactly those three are silhouettes.
        let far = DVec3::splat(100.0);
        assert_eq!(e.iter().filter(|e| e.is_silhouette(far.extend(1.0))).count(), 3);
        let mut open = tet.clone();
        open.indices.truncate(9);
        let e = edges(&open);
        assert_eq!((e.len(), e.iter().filter(|e| e.n1.is_none()).count()), (6, 3));
    }
}
