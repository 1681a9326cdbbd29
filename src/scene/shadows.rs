//! Shadow maps as the scene asks for them, and the one derivation of each light's views: the
//! GPU draws and samples them (render/), the tests and `conform` derive their tolerance band
//! from the same texels (see docs/shadows.md).

use glam::{DMat4, DVec3};

use super::{Light, Object, Scene, MAX_LIGHTS};
use crate::{Error, Result};

/// Texels along a side of each light view's map by default (pyrender's).
pub const DEFAULT_RESOLUTION: u32 = 2048;
/// PCF taps along a side by default.
pub const DEFAULT_KERNEL: u32 = 3;
/// The widest PCF kernel (taps along a side).
pub const MAX_KERNEL: u32 = 9;
/// Where the maps' depth range starts: [1/2, 1] rather than [0, 1], so every stored depth
/// has the same float exponent and the constant bias (in units of 2^(e − 23), Vulkan's r for
/// a float format) covers the absolute rounding of the f32 transforms at every depth.
pub const DEPTH_FROM: f64 = 0.5;

/// The views of one light at most: a cube's six.
pub const MAX_VIEWS_PER_LIGHT: usize = 6;
/// A spot light wider than this (its outer half-angle, degrees) is drawn as a point light's
/// six views: one perspective map would need a field of view near 180°.
pub const WIDEST_SPOT_VIEW: f64 = 60.0;

/// Shadow maps: which lights cast, at what resolution, through what filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shadows {
    /// Texels along each side of each view's map, 16 to the device's largest image.
    pub resolution: u32,
    /// PCF taps along each side, odd, 1 to [`MAX_KERNEL`]: 1 is the hardware's 2×2 depth
    /// comparison alone; K averages K × K of them one texel apart.
    pub kernel: u32,
    /// Bit i: `Scene::lights[i]` casts; the others light every point as before.
    pub casters: u8,
}

impl Default for Shadows {
    /// Every light casts, 2048² maps, 3 × 3 PCF.
    fn default() -> Shadows {
        Shadows {
            resolution: DEFAULT_RESOLUTION,
            kernel: DEFAULT_KERNEL,
            casters: u8::MAX,
        }
    }
}

/// One view of a light's shadow: a map of `resolution`² texels, one tile of the atlas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightView {
    /// Which of the scene's lights.
    pub light: usize,
    /// World → the map's clip space: x and y in [−1, 1] across the map, depth in [1/2, 1]
    /// toward the light's far side (standard Z; see [`DEPTH_FROM`]).
    pub view_proj: DMat4,
    /// Whether the projection is a perspective one (spot and point lights).
    pub perspective: bool,
    /// A texel's width: in world units for an orthographic view, in radians (at unit
    /// distance along its axis) for a perspective one.
    pub texel: f64,
    /// The view's axis: the direction it looks along (unit).
    pub axis: DVec3,
    /// The eye of a perspective view.
    pub eye: DVec3,
}

impl LightView {
    /// A texel's width in world units at world point `p` (across the light's rays).
    pub fn texel_at(&self, p: DVec3) -> f64 {
        match self.perspective {
            true => self.texel * (p - self.eye).dot(self.axis).abs(),
            false => self.texel,
        }
    }
}

impl Shadows {
    /// Checks the numbers the GPU will see.
    pub fn validate(&self, lights: usize) -> Result<()> {
        if !(16..=16384).contains(&self.resolution) {
            return Err(Error::limit("shadow map", self.resolution, "16 to 16384 texels a side"));
        }
        if self.kernel.is_multiple_of(2) || !(1..=MAX_KERNEL).contains(&self.kernel) {
            let rule = format!("an odd number of taps from 1 to {MAX_KERNEL}");
            return Err(Error::limit("shadow kernel", self.kernel, rule));
        }
        if (0..lights.min(MAX_LIGHTS)).all(|i| self.casters & (1 << i) == 0) {
            return Err(Error::limit(
                "shadows",
                "no light casts",
                "at least one light with cast_shadows",
            ));
        }
        Ok(())
    }

    /// Whether light `i` casts.
    pub fn casts(&self, i: usize) -> bool {
        i < MAX_LIGHTS && self.casters & (1 << i) != 0
    }

    /// How far, in texels, a map may move a shadow's edge: the kernel's half-width, half a
    /// texel for the 2×2 filter's ramp between two texel centres, and half a texel for the
    /// caster's silhouette rasterised to texel centres (docs/shadows.md).
    pub fn reach(&self) -> f64 {
        (self.kernel / 2) as f64 + 1.0
    }

    /// The casters' slope-scaled depth bias (Vulkan's `depthBiasSlopeFactor`): one texel of
    /// the caster's own slope, for the rounding of depth interpolated at texel centres. The
    /// receiver's bias is its own plane's (shaders/common.glsl, `visibility`): each tap
    /// compares the plane's depth at the tap, less one texel of its slope along each axis for
    /// the 2×2 filter (docs/shadows.md).
    pub const SLOPE_BIAS: f32 = 1.0;

    /// The constant depth bias, in units of 2^(e − 23) at the maps' depths (see
    /// [`DEPTH_FROM`]): the f32 rounding of the two transforms to light space.
    pub const CONSTANT_BIAS: f32 = 16.0;

    /// Every view of the casting lights of `scene`, in light order: a directional light's
    /// orthographic one fitted to the casters' bounds, a spot light's perspective one over
    /// its cone, a point light's six (+x, −x, +y, −y, +z, −z), each a little wider than 90° so
    /// a kernel at a face's edge stays on its face.
    pub fn views(&self, scene: &Scene) -> Vec<LightView> {
        let corners = caster_corners(scene);
        let res = self.resolution as f64;
        // Texels a kernel reads past a point: the fit leaves that much room at each side.
        let margin = (self.reach() + 1.0) / res;
        let mut views = Vec::new();
        for (i, light) in scene.lights.iter().enumerate().filter(|(i, _)| self.casts(*i)) {
            match *light {
                Light::Directional { direction, .. } => {
                    let axis = -direction;
                    let look = look_along(DVec3::ZERO, axis);
                    let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
                    for c in &corners {
                        let q = look.transform_point3(*c);
                        lo = lo.min(q);
                        hi = hi.max(q);
                    }
                    if corners.is_empty() {
                        (lo, hi) = (-DVec3::ONE, DVec3::ONE);
                    }
                    // Square texels: the larger side for both, with the kernel's margin.
                    let centre = (lo + hi) * 0.5;
                    let half = ((hi.x - lo.x).max(hi.y - lo.y) * 0.5).max(1e-9) * (1.0 + 2.0 * margin);
                    // Looking down −z: near is the largest z, far the smallest, each padded by
                    // a hundredth of the larger of depth and width (a flat scene seen straight
                    // on has no depth, and its casters must still lie inside, not on, the
                    // range's ends).
                    let pad = 0.01 * (hi.z - lo.z).max(half);
                    let (near, far) = (-hi.z - pad, -lo.z + pad);
                    let proj = orthographic(centre.x, centre.y, half, near, far);
                    views.push(LightView {
                        light: i,
                        view_proj: depth_from() * proj * look,
                        perspective: false,
                        texel: 2.0 * half / res,
                        axis,
                        eye: DVec3::ZERO,
                    });
                }
                Light::Spot {
                    position,
                    direction,
                    outer_deg,
                    ..
                } if outer_deg <= WIDEST_SPOT_VIEW => {
                    let tan = outer_deg.to_radians().tan() * (1.0 + 2.0 * margin);
                    views.push(perspective_view(i, position, direction, tan, res, &corners));
                }
                _ => {
                    let position = light.position().unwrap_or_default();
                    let tan = 1.0 + 2.0 * margin;
                    for axis in [DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z] {
                        views.push(perspective_view(i, position, axis, tan, res, &corners));
                    }
                }
            }
        }
        views
    }
}

/// Tiles across and down of the atlas that holds `views` views: the most nearly square grid.
pub fn atlas_grid(views: usize) -> (u32, u32) {
    let across = (views as f64).sqrt().ceil().max(1.0) as u32;
    (across, (views as u32).div_ceil(across).max(1))
}

/// Whether `object` casts a shadow: opaque and in the pose its vertex buffer holds (a skinned
/// or morphed mesh moves on the GPU, where the shadow pass does not follow it, and a blended
/// one lets light through; `Scene::note_unapplied` says so).
pub fn casts_shadow(object: &Object) -> bool {
    object.material.blend.is_none() && !object.deformed()
}

/// The world corners of every casting object's bounds.
fn caster_corners(scene: &Scene) -> Vec<DVec3> {
    let mut out = Vec::new();
    for o in scene.objects.iter().filter(|o| casts_shadow(o)) {
        let (lo, hi) = o.mesh.bounds();
        for k in 0..8 {
            let c = DVec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            out.push(o.transform.transform_point3(c));
        }
    }
    out
}

/// World → a right-handed view at `eye` looking down its −z along unit `axis`.
fn look_along(eye: DVec3, axis: DVec3) -> DMat4 {
    let up = if axis.y.abs() < 0.9 { DVec3::Y } else { DVec3::Z };
    let x = axis.cross(up).normalize();
    let y = x.cross(axis);
    let rotation = DMat4::from_cols(
        glam::DVec4::new(x.x, y.x, -axis.x, 0.0),
        glam::DVec4::new(x.y, y.y, -axis.y, 0.0),
        glam::DVec4::new(x.z, y.z, -axis.z, 0.0),
        glam::DVec4::W,
    );
    rotation * DMat4::from_translation(-eye)
}

/// A perspective view from `eye` along `axis` whose half-width at unit distance is `tan`,
/// its depth range over `corners` (the casters).
fn perspective_view(light: usize, eye: DVec3, axis: DVec3, tan: f64, res: f64, corners: &[DVec3]) -> LightView {
    let axis = axis.normalize();
    let far = corners
        .iter()
        .map(|c| (*c - eye).length())
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.01;
    // Near: the closest caster point along the axis, bounded so depth keeps its precision
    // (a light inside the scene's bounds has casters all around it).
    let closest = (corners.iter())
        .map(|c| (*c - eye).dot(axis))
        .filter(|d| *d > 0.0)
        .fold(f64::MAX, f64::min);
    let near = (closest * 0.5).clamp(far * 1e-3, far * 0.5);
    let look = look_along(eye, axis);
    let proj = perspective(tan, near, far);
    LightView {
        light,
        view_proj: depth_from() * proj * look,
        perspective: true,
        texel: 2.0 * tan / res,
        axis,
        eye,
    }
}

/// View → clip: x, y from (cx, cy) ± half to ±1, depth from −near (0) to −far (1).
#[rustfmt::skip]
fn orthographic(cx: f64, cy: f64, half: f64, near: f64, far: f64) -> DMat4 {
    DMat4::from_cols_array(&[
        1.0 / half, 0.0, 0.0, 0.0,
        0.0, 1.0 / half, 0.0, 0.0,
        0.0, 0.0, -1.0 / (far - near), 0.0,
        -cx / half, -cy / half, -near / (far - near), 1.0,
    ])
}

/// View → clip: x, y from ±tan at unit distance to ±1, depth from near (0) to far (1).
#[rustfmt::skip]
fn perspective(tan: f64, near: f64, far: f64) -> DMat4 {
    DMat4::from_cols_array(&[
        1.0 / tan, 0.0, 0.0, 0.0,
        0.0, 1.0 / tan, 0.0, 0.0,
        0.0, 0.0, far / (near - far), -1.0,
        0.0, 0.0, near * far / (near - far), 0.0,
    ])
}

/// Clip space's depth [0, 1] moved to [`DEPTH_FROM`, 1].
fn depth_from() -> DMat4 {
    let scale = DMat4::from_scale(DVec3::new(1.0, 1.0, 1.0 - DEPTH_FROM));
    DMat4::from_translation(DVec3::new(0.0, 0.0, DEPTH_FROM)) * scale
}
