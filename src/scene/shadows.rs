//! Shadow maps as the scene asks for them, and the one derivation of each light's views: the
//! GPU draws and samples them (render/), the tests and `conform` derive their tolerance band
//! from the same texels (see docs/shadows.md).

use glam::{DMat4, DVec2, DVec3};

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
        // Each object's bounds once (a mesh's bounds scan its vertices): the casters' for the
        // fits and depth ranges, everything's for what the camera sees.
        let boxes: Vec<(bool, [DVec3; 8])> = (scene.objects.iter())
            .map(|o| (casts_shadow(o), world_corners(o)))
            .collect();
        let everything: Vec<DVec3> = boxes.iter().flat_map(|(_, c)| *c).collect();
        let corners: Vec<DVec3> = (boxes.iter().filter(|(casts, _)| *casts))
            .flat_map(|(_, c)| *c)
            .collect();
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
                    // Across the light, only what the camera sees needs a texel: the casters'
                    // bounds are narrowed to it where that at least halves the texel (a large
                    // ground seen in part keeps its detail; a scene mostly in view keeps one
                    // map as the camera moves, and a turntable keeps its maps).
                    if let Some((seen_lo, seen_hi)) = seen_bounds(scene, &everything, &look) {
                        let (a, b) = snapped(lo.max(seen_lo).truncate(), hi.min(seen_hi).truncate());
                        let (a, b) = (a.max(lo.truncate()), b.min(hi.truncate()));
                        if a.x < b.x && a.y < b.y && 2.0 * (b - a).max_element() <= (hi - lo).truncate().max_element() {
                            (lo, hi) = (a.extend(lo.z), b.extend(hi.z));
                        }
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

/// The world corners of `o`'s bounds.
fn world_corners(o: &Object) -> [DVec3; 8] {
    let (lo, hi) = o.mesh.bounds();
    crate::mesh::box_corners(lo, hi).map(|c| o.transform.transform_point3(c))
}

/// The bounds, in the light's view `look`, of what the camera can see of the scene: the
/// camera's frustum (its far end at the scene's farthest depth) clipped to the box of
/// `corners`, those of every object's bounds. `None` where the two do not meet, or where an
/// object is skinned or morphed (its bounds are its bind pose's, not where the GPU draws it).
fn seen_bounds(scene: &Scene, corners: &[DVec3], look: &DMat4) -> Option<(DVec3, DVec3)> {
    if scene.objects.iter().any(Object::deformed) {
        return None;
    }
    let (lo, hi) = corners
        .iter()
        .fold((DVec3::MAX, DVec3::MIN), |(l, h), c| (l.min(*c), h.max(*c)));
    let eps = 1e-9 * ((hi - lo).length() + lo.abs().max(hi.abs()).max_element());
    let cam = &scene.camera;
    let ahead = -cam.basis().2;
    let depths = corners.iter().map(|c| (*c - cam.eye).dot(ahead));
    let (near, far) = depths.fold((f64::MAX, f64::MIN), |(n, f), d| (n.min(d), f.max(d)));
    if corners.is_empty() || near > cam.far || far < cam.near {
        return None;
    }
    // A scene flat across the view (a ground seen straight on) still gets a slab to clip.
    let near = near.max(cam.near);
    let far = far.min(cam.far).max(near + eps);
    let (w, h) = (scene.size.0.max(1), scene.size.1.max(1));
    let frustum: [DVec3; 8] = std::array::from_fn(|k| {
        let (x, y) = ((k & 1) as u32 * w, (k >> 1 & 1) as u32 * h);
        let (o, d) = cam.ray(x as f64, y as f64, w, h);
        let depth = if k & 4 == 0 { near } else { far };
        o + d * ((depth - (o - cam.eye).dot(ahead)) / d.dot(ahead))
    });
    let (frustum, scene_box) = (Hull::new(frustum), Hull::boxed(lo, hi));
    let inside = |p: DVec3| frustum.contains(p, eps) && scene_box.contains(p, eps);
    // The vertices of the intersection of two convex hulls: the corners of each inside the
    // other, and where an edge of each crosses a face of the other.
    let mut points: Vec<DVec3> = Vec::new();
    for (a, b) in [(&frustum, &scene_box), (&scene_box, &frustum)] {
        points.extend(a.corners.iter().copied().filter(|p| inside(*p)));
        for (p, q) in a.edges() {
            for (n, d) in b.planes {
                let t = (d - n.dot(p)) / n.dot(q - p);
                if (0.0..=1.0).contains(&t) && inside(p + (q - p) * t) {
                    points.push(p + (q - p) * t);
                }
            }
        }
    }
    let seen = points.iter().map(|p| look.transform_point3(*p));
    let (lo, hi) = seen.fold((DVec3::MAX, DVec3::MIN), |(l, h), q| (l.min(q), h.max(q)));
    (!points.is_empty()).then_some((lo, hi))
}

/// `lo..hi` widened to a grid: its larger side up to a quarter power of two, its ends out to
/// eighths of that. A moving camera then changes the map only when its view crosses a cell,
/// so the maps are kept and the shadows' edges hold still in between.
fn snapped(lo: DVec2, hi: DVec2) -> (DVec2, DVec2) {
    let side = (hi - lo).max_element().max(1e-30);
    let step = ((side.log2() * 4.0).ceil() / 4.0).exp2() / 8.0;
    ((lo / step).floor() * step, (hi / step).ceil() * step)
}

/// A convex hexahedron: its corners indexed by three bits (x, y, z), its faces as the
/// half-spaces n·p ≤ d with n unit.
struct Hull {
    corners: [DVec3; 8],
    planes: [(DVec3, f64); 6],
}

impl Hull {
    /// The hexahedron of `corners`, each face through its four (planar) corners, its normal
    /// that of the largest of the face's four triangles: a frustum's near face may be tiny,
    /// and so may a side face's triangles through its near edge.
    fn new(corners: [DVec3; 8]) -> Hull {
        let centre = corners.iter().sum::<DVec3>() / 8.0;
        let planes = std::array::from_fn(|f| {
            let (bit, side) = (1 << (f / 2), (f % 2) * (1 << (f / 2)));
            let face: Vec<DVec3> = (0..8).filter(|k| k & bit == side).map(|k| corners[k]).collect();
            let triangles = [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]];
            let normals = triangles.map(|[a, b, c]| (face[b] - face[a]).cross(face[c] - face[a]));
            let n = (normals.into_iter())
                .max_by(|a, b| a.length_squared().total_cmp(&b.length_squared()))
                .unwrap_or_default()
                .normalize_or_zero();
            let n = if n.dot(centre - face[0]) > 0.0 { -n } else { n };
            (n, n.dot(face[0]))
        });
        Hull { corners, planes }
    }

    /// The axis-aligned box `lo..hi`, which may be flat (a plane alone).
    fn boxed(lo: DVec3, hi: DVec3) -> Hull {
        let corners = crate::mesh::box_corners(lo, hi);
        let planes = std::array::from_fn(|f| {
            let axis = DVec3::AXES[f / 2];
            match f % 2 {
                0 => (-axis, -lo.dot(axis)),
                _ => (axis, hi.dot(axis)),
            }
        });
        Hull { corners, planes }
    }

    fn contains(&self, p: DVec3, eps: f64) -> bool {
        self.planes.iter().all(|(n, d)| n.dot(p) <= d + eps)
    }

    /// The twelve edges: corners one bit apart.
    fn edges(&self) -> impl Iterator<Item = (DVec3, DVec3)> + '_ {
        (0..8).flat_map(move |k| {
            [1, 2, 4]
                .into_iter()
                .filter(move |b| k & b == 0)
                .map(move |b| (self.corners[k], self.corners[k | b]))
        })
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conform::shadows::{scene, ShadowCase};
    use crate::shading::Preset;

    /// The conformance sphere over its plane widened to 100 × 100, seen from `eye`.
    fn large_ground(eye: DVec3) -> Scene {
        let mut s = scene(ShadowCase::Directional, Preset::BlinnPhong, Shadows::default()).unwrap();
        s.objects[1].transform = DMat4::from_scale(DVec3::new(50.0, 1.0, 50.0));
        s.camera = crate::scene::Camera::look_at(eye, DVec3::new(0.0, 0.4, 0.0));
        s
    }

    /// `s` moved by `offset`, camera and all.
    fn moved(mut s: Scene, offset: DVec3) -> Scene {
        s.camera.eye += offset;
        s.camera.target += offset;
        for o in &mut s.objects {
            o.transform = DMat4::from_translation(offset) * o.transform;
        }
        s
    }

    /// Asserts that every point of the ground (y = `at.y`, 50 either side of `at`) that a
    /// 33 × 33 grid of the camera's rays meets lands inside the distant light's map with the
    /// kernel's margin to spare; the number of points it met.
    fn covers_the_seen_ground(what: &str, s: &Scene, at: DVec3) -> usize {
        let settings = Shadows::default();
        let view = settings.views(s)[0];
        let inner = 1.0 / (1.0 + 2.0 * (settings.reach() + 1.0) / settings.resolution as f64);
        let (width, height) = s.size;
        let mut met = 0;
        for y in 0..=32 {
            for x in 0..=32 {
                let (px, py) = (x as f64 * width as f64 / 32.0, y as f64 * height as f64 / 32.0);
                let (o, d) = s.camera.ray(px, py, width, height);
                let t = (at.y - o.y) / d.y;
                let p = o + d * t;
                let depth = t * d.dot(-s.camera.basis().2);
                let (off_x, off_z) = ((p.x - at.x).abs(), (p.z - at.z).abs());
                if t <= 0.0 || off_x > 50.0 || off_z > 50.0 || depth > s.camera.far || depth < s.camera.near {
                    continue;
                }
                met += 1;
                let q = view.view_proj.project_point3(p);
                let (qx, qy) = (q.x.abs(), q.y.abs());
                assert!(
                    qx <= inner + 1e-6 && qy <= inner + 1e-6,
                    "{what}: ground point {p} maps to {q}"
                );
            }
        }
        met
    }

    #[test]
    fn a_distant_lights_map_covers_what_the_camera_sees_of_a_large_ground_and_is_finer_for_it() {
        let mut whole = large_ground(DVec3::new(0.0, 400.0, 1.0));
        whole.camera.far = 1000.0;
        let above = large_ground(DVec3::new(0.0, 4.0, 2.0));
        let (w, n) = (Shadows::default().views(&whole)[0], Shadows::default().views(&above)[0]);
        assert!(
            n.texel * 8.0 < w.texel,
            "seen in part: texel {} against {}",
            n.texel,
            w.texel
        );

        // Each kind of camera, narrowed or not, sees no ground outside the map.
        let mut ortho = large_ground(DVec3::new(0.0, 6.0, 3.0));
        (ortho.camera.ortho, ortho.camera.near) = (Some(3.0), 0.0);
        let mut off_centre = above.clone();
        off_centre.camera.intrinsics = Some([0.8, 0.9, 0.15, 0.8]);
        let mut unbounded = above.clone();
        unbounded.camera.far = f64::INFINITY;
        let inside = large_ground(DVec3::new(3.0, 1.0, 3.0));
        let offset = DVec3::splat(1e7);
        let far_away = moved(above.clone(), offset);
        let cases = [
            ("from above", &above, DVec3::ZERO),
            ("orthographic, near 0", &ortho, DVec3::ZERO),
            ("off-centre intrinsics", &off_centre, DVec3::ZERO),
            ("infinite far plane", &unbounded, DVec3::ZERO),
            ("inside the scene's box", &inside, DVec3::ZERO),
            ("translated by 1e7", &far_away, offset),
            ("the whole ground", &whole, DVec3::ZERO),
        ];
        for (what, s, at) in cases {
            let met = covers_the_seen_ground(what, s, at);
            assert!(met > 50, "{what}: {met} rays met the ground");
        }
    }

    #[test]
    fn a_scene_mostly_in_view_keeps_the_casters_fit() {
        // The conformance scene is mostly in view (its plane's near corners are not): its map
        // is the casters' bounds, as before the fit knew of the camera, whichever way it turns.
        let s = scene(ShadowCase::Directional, Preset::BlinnPhong, Shadows::default()).unwrap();
        let mut away = s.clone();
        away.camera = crate::scene::Camera::look_at(DVec3::new(0.0, 60.0, 60.0), DVec3::ZERO);
        let before = Shadows::default().views(&away)[0].view_proj;
        for k in 0..8 {
            let mut turned = s.clone();
            turned.camera = s.camera.orbit(k, 8);
            assert_eq!(Shadows::default().views(&turned)[0].view_proj, before, "orbit {k}/8");
        }
    }
}
