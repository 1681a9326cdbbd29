//! The camera, perspective or orthographic, and its matrices, built in f64.
//!
//! Conventions (Vulkan): clip-space y points down and NDC depth is [0, 1]. The projection
//! flips y so that world +Y is up on screen and image row 0 is the top. Depth is reversed-Z —
//! the near plane maps to 1, the far plane to 0, the depth buffer is cleared to 0 and the test
//! is GREATER — which with D32_SFLOAT keeps relative precision near 2^-24 at every distance.
//!
//! Everything is camera-relative: the view matrix is the rotation alone and object matrices
//! are translated by −eye on the CPU in f64, so the GPU never sees large coordinates.

use glam::{DMat3, DMat4, DVec3, DVec4};

use crate::{Error, Result};

/// A perspective or orthographic camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position in world space.
    pub eye: DVec3,
    /// The point looked at.
    pub target: DVec3,
    /// Approximate up direction.
    pub up: DVec3,
    /// Vertical field of view in degrees, in (0, 180), of a perspective camera.
    pub fov_y_deg: f64,
    /// `Some(h)`: an orthographic camera whose view is 2h high (glTF's `ymag` is h), in world
    /// units; `fov_y_deg` is then unused. `None`: perspective.
    pub ortho: Option<f64>,
    /// A perspective camera given as pinhole intrinsics in the OpenCV convention, relative to
    /// the image: (fx / w, fy / h, cx / w, cy / h), the principal point (cx, cy) measured
    /// from the top-left corner, y down. They replace `fov_y_deg` (which
    /// [`Camera::from_intrinsics`] sets to fy's equivalent) and the image's aspect, and scale
    /// with the output size.
    pub intrinsics: Option<[f64; 4]>,
    /// Near plane distance, > 0.
    pub near: f64,
    /// Far plane distance, > near.
    pub far: f64,
}

impl Default for Camera {
    /// The canonical camera: at (0, 0, 3) looking at the origin.
    fn default() -> Camera {
        Camera::look_at(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO)
    }
}

impl Camera {
    /// A perspective camera at `eye` looking at `target` with the defaults every loader
    /// shares: +Y up, a 45° vertical field of view, near 0.1, far 100.
    pub fn look_at(eye: DVec3, target: DVec3) -> Camera {
        Camera {
            eye,
            target,
            up: DVec3::Y,
            fov_y_deg: 45.0,
            ortho: None,
            intrinsics: None,
            near: 0.1,
            far: 100.0,
        }
    }

    /// Checks that the camera defines a projection.
    pub fn validate(&self) -> Result<()> {
        let v = |what: &str, x: DVec3| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(Error::limit(
                    format!("camera {what}"),
                    format!("{x:?}"),
                    "finite numbers",
                ))
            }
        };
        v("eye", self.eye)?;
        v("target", self.target)?;
        v("up", self.up)?;
        let forward = self.target - self.eye;
        if forward.length() <= 1e-12 * self.eye.length().max(1.0) {
            return Err(Error::limit(
                "camera target",
                format!("{:?}", self.target),
                "a point distinct from the eye",
            ));
        }
        if forward.normalize().cross(self.up).length() <= 1e-9 {
            return Err(Error::limit(
                "camera up",
                format!("{:?}", self.up),
                "a direction not parallel to the view direction",
            ));
        }
        if let Some(k) = self.intrinsics {
            let ok = k.iter().all(|v| v.is_finite()) && k[0] > 0.0 && k[1] > 0.0 && self.ortho.is_none();
            if !ok {
                return Err(Error::limit(
                    "camera intrinsics (fx/w, fy/h, cx/w, cy/h)",
                    format!("{k:?}"),
                    "finite, fx and fy > 0, and a perspective camera",
                ));
            }
        }
        match self.ortho {
            None if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) => {
                return Err(Error::limit("camera fov_y", self.fov_y_deg, "degrees in (0, 180)"));
            }
            Some(h) if !(h > 0.0 && h.is_finite()) => {
                return Err(Error::limit("camera ortho", h, "a finite half-height > 0"));
            }
            Some(_) if !self.far.is_finite() => {
                return Err(Error::limit(
                    "camera far",
                    self.far,
                    "finite for an orthographic camera",
                ));
            }
            _ => {}
        }
        // An orthographic view may start at the eye; a perspective one may not.
        if !(self.near.is_finite() && (self.near > 0.0 || self.ortho.is_some() && self.near == 0.0)) {
            return Err(Error::limit("camera near", self.near, "a finite distance > 0"));
        }
        // NaN compares false: refused too.
        if self.far.partial_cmp(&self.near) != Some(std::cmp::Ordering::Greater) {
            return Err(Error::limit(
                "camera far",
                self.far,
                format!("a distance > near ({}), or inf", self.near),
            ));
        }
        Ok(())
    }

    /// The camera's orthonormal basis: (right, up, back), back = −forward.
    pub fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let back = (self.eye - self.target).normalize();
        let right = self.up.cross(back).normalize();
        let up = back.cross(right);
        (right, up, back)
    }

    /// World directions → view space (rotation only; view space looks down −Z).
    pub fn rotation(&self) -> DMat3 {
        let (r, u, b) = self.basis();
        DMat3::from_cols(r, u, b).transpose()
    }

    /// A perspective camera at `eye` with OpenCV intrinsics `fx, fy, cx, cy` in pixels of a
    /// `width × height` image, looking along `forward` (OpenCV's +z) with image rows running
    /// along `down` (its +y).
    #[allow(clippy::too_many_arguments)]
    pub fn from_intrinsics(
        [fx, fy, cx, cy]: [f64; 4],
        (width, height): (u32, u32),
        eye: DVec3,
        forward: DVec3,
        down: DVec3,
        near: f64,
        far: f64,
    ) -> Camera {
        let (w, h) = (width as f64, height as f64);
        Camera {
            eye,
            target: eye + forward,
            up: -down,
            fov_y_deg: 2.0 * (h / (2.0 * fy)).atan().to_degrees(),
            ortho: None,
            intrinsics: Some([fx / w, fy / h, cx / w, cy / h]),
            near,
            far,
        }
    }

    /// The perspective lens (fx / w, fy / h, cx / w, cy / h) at output aspect w / h: the
    /// intrinsics, or the centred ones of `fov_y_deg`.
    pub fn lens(&self, aspect: f64) -> [f64; 4] {
        self.intrinsics.unwrap_or_else(|| {
            let t = (self.fov_y_deg.to_radians() * 0.5).tan();
            [0.5 / (t * aspect), 0.5 / t, 0.5, 0.5]
        })
    }

    /// View space → clip space, reversed-Z, y flipped for Vulkan.
    pub fn projection(&self, aspect: f64) -> DMat4 {
        if let Some(h) = self.ortho {
            // z_ndc = (far + z) / (far - near): 1 at z = -near, 0 at z = -far; w = 1.
            let d = self.far - self.near;
            return DMat4::from_cols(
                DVec4::new(1.0 / (h * aspect), 0.0, 0.0, 0.0),
                DVec4::new(0.0, -1.0 / h, 0.0, 0.0),
                DVec4::new(0.0, 0.0, 1.0 / d, 0.0),
                DVec4::new(0.0, 0.0, self.far / d, 1.0),
            );
        }
        let [fx, fy, cx, cy] = self.lens(aspect);
        let (n, fa) = (self.near, self.far);
        // z_ndc = (a z + b) / -z with a = n/(f-n), b = n f/(f-n): 1 at z = -n, 0 at z = -far.
        // An infinite far plane (a = 0, b = n) is the limit, and the most precise: z_clip = n
        // exactly, so depth is n / w with no rounding of its own.
        let (a, b) = if fa.is_infinite() {
            (0.0, n)
        } else {
            (n / (fa - n), n * fa / (fa - n))
        };
        // x_ndc = 2 fx x / d + 2 cx − 1 at distance d = −z in front, y (down) alike.
        DMat4::from_cols(
            DVec4::new(2.0 * fx, 0.0, 0.0, 0.0),
            DVec4::new(0.0, -2.0 * fy, 0.0, 0.0),
            DVec4::new(1.0 - 2.0 * cx, 1.0 - 2.0 * cy, a, -1.0),
            DVec4::new(0.0, 0.0, b, 0.0),
        )
    }

    /// The distance in front of the eye along the view axis of a point whose reversed-Z
    /// depth is `z` (the inverse of [`Camera::projection`]'s depth); +inf for z ≤ 0, where
    /// nothing was drawn.
    pub fn view_depth(&self, z: f64) -> f64 {
        let (n, f) = (self.near, self.far);
        if z <= 0.0 {
            return f64::INFINITY;
        }
        match (self.ortho, f.is_infinite()) {
            (Some(_), _) => f - z * (f - n),
            (None, true) => n / z,
            // z = b/d − a with a = n/(f−n), b = n f/(f−n).
            (None, false) => (n * f / (f - n)) / (z + n / (f - n)),
        }
    }

    /// Camera-relative world → clip: projection × rotation.
    pub fn view_projection(&self, aspect: f64) -> DMat4 {
        self.projection(aspect) * DMat4::from_mat3(self.rotation())
    }

    /// The world-space ray (origin, unit direction) through image point (x, y) in pixels,
    /// where (0, 0) is the top-left corner of the image and pixel centres sit at +0.5.
    pub fn ray(&self, x: f64, y: f64, width: u32, height: u32) -> (DVec3, DVec3) {
        let aspect = width as f64 / height as f64;
        let ndc_x = 2.0 * x / width as f64 - 1.0;
        let ndc_y = 2.0 * y / height as f64 - 1.0; // down
        let (r, u, b) = self.basis();
        match self.ortho {
            Some(h) => (self.eye + r * (ndc_x * h * aspect) - u * (ndc_y * h), -b),
            None => {
                let [fx, fy, cx, cy] = self.lens(aspect);
                let (sx, sy) = ((x / width as f64 - cx) / fx, (y / height as f64 - cy) / fy);
                (self.eye, (r * sx - u * sy - b).normalize())
            }
        }
    }

    /// The direction of [`Camera::ray`].
    pub fn ray_direction(&self, x: f64, y: f64, width: u32, height: u32) -> DVec3 {
        self.ray(x, y, width, height).1
    }

    /// Toward the eye in homogeneous form: from point p, `xyz − w p` points at the eye. A
    /// perspective eye is a point (the origin of camera-relative space, w = 1); an
    /// orthographic one is a direction (the view's back vector, w = 0), as a distant light is.
    pub fn eye_vector(&self, camera_relative: bool) -> DVec4 {
        match self.ortho {
            Some(_) => self.basis().2.extend(0.0),
            None if camera_relative => DVec4::W,
            None => self.eye.extend(1.0),
        }
    }

    /// How far the view reaches from its axis sideways and up or down (the larger side of an
    /// off-centre view) at `distance` in front of the eye, at output aspect `aspect`, in world
    /// units.
    pub fn half_extents_at(&self, distance: f64, aspect: f64) -> (f64, f64) {
        match self.ortho {
            Some(h) => (h * aspect, h),
            None => {
                let [fx, fy, cx, cy] = self.lens(aspect);
                (distance * cx.max(1.0 - cx) / fx, distance * cy.max(1.0 - cy) / fy)
            }
        }
    }

    /// The camera moved `k / n` of the way round a circle about the target, around the up
    /// axis (counter-clockwise seen from above): frame k of an n-frame turntable.
    pub fn orbit(&self, k: u32, n: u32) -> Camera {
        let angle = std::f64::consts::TAU * k as f64 / n.max(1) as f64;
        let axis = self.up.normalize();
        let offset = glam::DQuat::from_axis_angle(axis, angle) * (self.eye - self.target);
        Camera {
            eye: self.target + offset,
            ..*self
        }
    }

    /// A camera looking along −Z at a bounding box, far enough that a sphere around it fits
    /// the vertical field of view with a margin.
    pub fn framing(lo: DVec3, hi: DVec3, fov_y_deg: f64, aspect: f64) -> Camera {
        let centre = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-6);
        let tan_v = (fov_y_deg.to_radians() * 0.5).tan();
        // The narrower of the vertical and horizontal half-angles has to hold the sphere.
        let half = tan_v.min(tan_v * aspect).atan();
        let distance = radius / half.sin() * 1.05;
        Camera {
            eye: centre + DVec3::Z * distance,
            target: centre,
            up: DVec3::Y,
            fov_y_deg,
            ortho: None,
            intrinsics: None,
            near: (distance - radius * 1.5).max(distance * 1e-3),
            far: distance + radius * 1.5,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn canonical() -> Camera {
        Camera::default()
    }

    #[test]
    fn reversed_z_maps_near_to_one_and_far_to_zero() {
        let c = canonical();
        let p = c.projection(1.0);
        let z = |d: f64| {
            let v = p * DVec4::new(0., 0., -d, 1.);
            v.z / v.w
        };
        assert!((z(0.1) - 1.0).abs() < 1e-12);
        assert!(z(100.0).abs() < 1e-12);
        assert!(z(1.0) > z(2.0));
    }

    #[test]
    fn world_up_is_image_top() {
        let c = canonical();
        let clip = c.view_projection(1.0) * (DVec3::Y - c.eye).extend(1.0);
        assert!(clip.y / clip.w < 0.0, "Vulkan NDC y < 0 is the top row");
        let d = c.ray_direction(256.0, 0.0, 512, 512);
        assert!(d.y > 0.0);
    }

    #[test]
    fn ray_and_projection_agree() {
        let c = canonical();
        let d = c.ray_direction(100.5, 300.5, 512, 512);
        let clip = c.view_projection(1.0) * (d * 2.5).extend(1.0);
        let (x, y) = ((clip.x / clip.w + 1.0) * 256.0, (clip.y / clip.w + 1.0) * 256.0);
        assert!((x - 100.5).abs() < 1e-9 && (y - 300.5).abs() < 1e-9, "{x} {y}");
    }

    #[test]
    fn an_orthographic_ray_and_its_projection_agree_and_keep_their_size_with_depth() {
        let c = Camera {
            ortho: Some(1.5),
            far: 10.0,
            ..canonical()
        };
        let (o, d) = c.ray(100.5, 300.5, 512, 256);
        assert_eq!(d, -DVec3::Z);
        for t in [0.5, 4.0] {
            let clip = c.view_projection(2.0) * (o - c.eye + d * t).extend(1.0);
            let (x, y) = ((clip.x + 1.0) * 256.0, (clip.y + 1.0) * 128.0);
            assert!(
                clip.w == 1.0 && (x - 100.5).abs() < 1e-9 && (y - 300.5).abs() < 1e-9,
                "{x} {y}"
            );
        }
        let z = |d: f64| (c.projection(1.0) * DVec4::new(0., 0., -d, 1.)).z;
        assert!((z(0.1) - 1.0).abs() < 1e-12 && z(10.0).abs() < 1e-12);
        assert!(Camera {
            far: f64::INFINITY,
            ..c
        }
        .validate()
        .is_err());
    }

    #[test]
    fn view_depth_inverts_the_projections_depth() {
        for far in [100.0, f64::INFINITY] {
            for ortho in [None, Some(1.5)] {
                let c = Camera {
                    ortho,
                    far: if ortho.is_some() { 100.0 } else { far },
                    ..canonical()
                };
                for d in [0.1, 0.7, 3.0, 42.0] {
                    let v = c.projection(1.0) * DVec4::new(0.0, 0.0, -d, 1.0);
                    assert!((c.view_depth(v.z / v.w) - d).abs() < 1e-9 * d, "{ortho:?} {far} {d}");
                }
                assert!(c.view_depth(0.0).is_infinite());
            }
        }
    }

    #[test]
    fn an_off_centre_intrinsic_camera_projects_each_ray_to_its_own_pixel() {
        let (w, h) = (64, 48);
        let c = Camera::from_intrinsics(
            [70.0, 55.0, 40.5, 20.0],
            (w, h),
            DVec3::new(0.2, 0.1, 3.0),
            DVec3::new(-0.1, 0.0, -1.0),
            -DVec3::Y,
            0.1,
            100.0,
        );
        c.validate().unwrap();
        let m = c.view_projection(w as f64 / h as f64);
        for (x, y) in [(0.5, 0.5), (40.5, 20.0), (63.5, 47.5), (10.0, 30.0)] {
            let (o, d) = c.ray(x, y, w, h);
            let p = m * (o + d * 2.5 - c.eye).extend(1.0);
            let (u, v) = ((p.x / p.w + 1.0) * 0.5 * w as f64, (p.y / p.w + 1.0) * 0.5 * h as f64);
            assert!((u - x).abs() < 1e-9 && (v - y).abs() < 1e-9, "({x}, {y}) -> ({u}, {v})");
        }
        // The principal point's ray is the view axis; fy gives the equivalent field of view.
        let (_, axis) = c.ray(40.5, 20.0, w, h);
        assert!((axis + c.basis().2).length() < 1e-12);
        assert!((c.fov_y_deg - 2.0 * (24.0f64 / 55.0).atan().to_degrees()).abs() < 1e-12);
        let bad = Camera {
            intrinsics: Some([0.0, 1.0, 0.5, 0.5]),
            ..c
        };
        assert!(bad.validate().is_err());
    }

    /// The GPU's projection and the reference's rays both start from `lens` and
    /// `eye_vector`: their numbers, worked by hand.
    #[test]
    fn the_lens_and_the_eye_are_the_cameras_numbers() {
        // 90° vertical field of view, tan 45° = 1, at aspect 2: fx/w = 0.5 / 2, fy/h = 0.5.
        let c = Camera {
            fov_y_deg: 90.0,
            ..canonical()
        };
        let lens = c.lens(2.0);
        assert!(
            (0..4).all(|k| (lens[k] - [0.25, 0.5, 0.5, 0.5][k]).abs() < 1e-12),
            "{lens:?}"
        );
        // OpenCV pixels over the image's size, the principal point from the top left.
        let eye = DVec3::new(1.0, 2.0, 3.0);
        let cv = Camera::from_intrinsics(
            [100.0, 80.0, 30.0, 20.0],
            (200, 100),
            eye,
            -DVec3::Z,
            -DVec3::Y,
            0.1,
            50.0,
        );
        assert_eq!(cv.lens(2.0), [0.5, 0.8, 0.15, 0.2]);
        // A perspective eye is a point (camera-relative: the origin); an orthographic one is
        // the direction back toward it.
        assert_eq!(cv.eye_vector(true), DVec4::W);
        assert_eq!(cv.eye_vector(false), DVec4::new(1.0, 2.0, 3.0, 1.0));
        let ortho = Camera {
            eye: DVec3::new(0.0, 0.0, 5.0),
            target: DVec3::ZERO,
            ortho: Some(1.0),
            ..canonical()
        };
        assert!(ortho
            .eye_vector(false)
            .abs_diff_eq(DVec4::new(0.0, 0.0, 1.0, 0.0), 1e-12));
    }
}
