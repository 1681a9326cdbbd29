//! The shadow maps' share of a budget. A map errs at the edges of the shadows it casts: each
//! edge is displaced or blurred by about a texel, so its error grows with the edge's length on
//! screen, with how much light the shadow takes away there, and with the texel's width in
//! pixels. [`edges`] finds those once per scene, from the casters' bounding spheres and exact
//! rays; the bench records them beside each measured row, the lab fits
//! [`super::ShadowKernel`] to them, and the chooser predicts each map with it.

use glam::DVec3;

use super::levels::bounding_sphere;
use crate::reference::{shade_fragment_lit, to_eye, trace, Lit};
use crate::scene::shadows::{atlas_grid, casts_shadow, LightView};
use crate::scene::{Scene, Shadows};

/// The map sizes a budget chooses among, coarsest first (the bench measures each).
pub const SHADOW_MAPS: [u32; 5] = [256, 512, 1024, 2048, 4096];
/// The PCF kernels it chooses among.
pub const SHADOW_KERNELS: [u32; 3] = [1, 3, 5];
/// The widest atlas side a budget chooses: 8192 is every desktop driver's least
/// maxImageDimension2D (Vulkan's own minimum is 4096), so a point light's six views stop at
/// 2048².
pub const MAX_BUDGET_ATLAS: u32 = 8192;
/// The map the edges' texel widths are taken at (they scale as 1/N from there).
const NOMINAL_RESOLUTION: u32 = 4096;

/// One caster's shadow edge under one light, where it lands in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowEdge {
    /// The casting light.
    pub light: usize,
    /// The caster.
    pub object: usize,
    /// The object the shadow falls on.
    pub receiver: usize,
    /// The edge's length on screen, pixels, times the mean squared colour (per channel,
    /// linear) the shadow takes away, over the image's W·H.
    pub weight: f64,
    /// The width of one map texel at the edge, in pixels, times the map's texels a side:
    /// divide by a resolution for that map's.
    pub texel_px_res: f64,
    /// The shadow's mean radius on screen, pixels: a tessellated caster's shadow is a
    /// polygon of that size.
    pub radius_px: f64,
}

impl super::ShadowKernel {
    /// The predicted MSE of `edges` under an N² map, N = `resolution`.
    pub fn mse(&self, edges: &[ShadowEdge], resolution: u32) -> f64 {
        (edges.iter())
            .map(|e| e.weight * self.gain * (e.texel_px_res / resolution as f64).powf(self.power))
            .sum()
    }
}

impl ShadowEdge {
    /// The MSE a caster of `stacks` stacks (or segments) adds along this edge, its shadow a
    /// polygon where the exact one is smooth: between a chord and its arc lies 2/3 of the
    /// chord times the sag, so per pixel of edge 2/3 of the sag in pixels, at the edge's
    /// contrast. Derived, not fitted.
    pub fn polygon_mse(&self, stacks: u32) -> f64 {
        self.weight * 2.0 / 3.0 * super::sag(self.radius_px, stacks)
    }
}

/// The shadow edges of `scene` that the camera sees: for each casting light and caster, the
/// ray from the caster's bounding sphere away from the light finds the receiver, and the
/// edge is the sphere's outline projected there (lengthened by 1/cos of the light's incidence,
/// magnified by a point light's spread, foreshortened toward the camera). None without
/// shadows, and none where a shadow lands on nothing or out of view (the torus's self-shadow
/// is not found: it falls on the caster itself).
pub fn edges(scene: &Scene) -> Vec<ShadowEdge> {
    let Some(settings) = scene.shadows else {
        return Vec::new();
    };
    // The texel's width per unit of resolution, taken at a fine map and the narrowest kernel:
    // the views' margin for the kernel's reach would otherwise widen it at coarse maps.
    let nominal = Shadows {
        resolution: NOMINAL_RESOLUTION,
        kernel: 1,
        ..settings
    };
    let views = nominal.views(scene);
    let (w, h) = scene.size;
    let aspect = w as f64 / h as f64;
    let vp = scene.camera.view_projection(aspect);
    let eye = scene.camera.eye;
    let (right, up, back) = scene.camera.basis();
    // Pixel coordinates of world point p, where it lies between the camera's near and far
    // planes.
    let pixel = |p: DVec3| {
        let depth = (eye - p).dot(back);
        let c = vp * (p - eye).extend(1.0);
        (depth >= scene.camera.near && depth <= scene.camera.far && c.w != 0.0)
            .then(|| glam::DVec2::new((c.x / c.w + 1.0) * 0.5 * w as f64, (c.y / c.w + 1.0) * 0.5 * h as f64))
    };
    let mut out = Vec::new();
    for (i, light) in scene.lights.iter().enumerate().filter(|(i, _)| settings.casts(*i)) {
        let alone = alone(scene, i);
        for (k, o) in scene.objects.iter().enumerate().filter(|(_, o)| casts_shadow(o)) {
            let (middle, reach) = bounding_sphere(&o.posed_mesh());
            let centre = o.transform.transform_point3(middle);
            let stretch = [DVec3::X, DVec3::Y, DVec3::Z]
                .map(|a| o.transform.transform_vector3(a).length())
                .into_iter()
                .fold(0.0f64, f64::max);
            let radius = reach * stretch;
            let travel = -light.toward(centre);
            if radius <= 0.0 || travel == DVec3::ZERO {
                continue;
            }
            if light.position().is_some_and(|q| (q - centre).length() <= radius) {
                continue; // the light inside the caster's bounds: no outline to project
            }
            let origin = centre + travel * radius * (1.0 + 1e-6);
            let Some((receiver, hit)) = trace(scene, origin, travel) else {
                continue;
            };
            let p = origin + travel * hit.distance;
            let Some(at) = pixel(p) else { continue };
            if at.x < 0.0 || at.y < 0.0 || at.x > w as f64 || at.y > h as f64 || !seen(scene, p) {
                continue;
            }
            let r = &scene.objects[receiver];
            let [a, b, c] = r
                .mesh
                .triangle(hit.triangle)
                .map(|v| r.transform.transform_point3(r.mesh.position(v)));
            let Some(n) = (b - a).cross(c - a).try_normalize() else {
                continue;
            };
            let to_eye = to_eye(scene, p).normalize_or_zero();
            let cos_l = n.dot(-travel).abs().max(0.05);
            let cos_v = n.dot(to_eye).abs().max(0.05);
            // Pixels per world unit at p, across the view.
            let d = radius * 1e-3;
            let ppw = [right, up]
                .map(|axis| pixel(p + axis * d).map_or(0.0, |q| (q - at).length() / d))
                .into_iter()
                .sum::<f64>()
                * 0.5;
            let Some(view) = view_at(&views, i, p) else { continue };
            let texel = view.texel_at(p) * nominal.resolution as f64;
            let spread = light
                .position()
                .map_or(1.0, |q| (p - q).length() / (centre - q).length());
            // The outline on the receiver: an ellipse of semi-axes r and r / cos_l, seen at
            // sqrt(cos_v) on average across it.
            let axis = radius * spread * ppw * cos_v.sqrt();
            let outline = std::f64::consts::TAU * (0.5 * (axis * axis + (axis / cos_l).powi(2))).sqrt();
            let lit = shade_fragment_lit(&alone, r, hit.triangle, hit.bary, Lit::Forced(1.0));
            let dark = shade_fragment_lit(&alone, r, hit.triangle, hit.bary, Lit::Forced(0.0));
            let contrast = (lit - dark).length_squared() / 3.0;
            out.push(ShadowEdge {
                light: i,
                object: k,
                receiver,
                weight: outline * contrast / (w as f64 * h as f64),
                texel_px_res: texel * ppw * (cos_v / cos_l).sqrt(),
                radius_px: outline / std::f64::consts::TAU,
            });
        }
    }
    out
}

/// One shadow configuration a budget may choose: its map and kernel, predicted error and
/// added time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowOption {
    /// Texels along a side of each view's map.
    pub resolution: u32,
    /// PCF taps along a side.
    pub kernel: u32,
    /// The predicted MSE of its shadow edges.
    pub mse: f64,
    /// The predicted added frame time, in [`super::CostModel`]'s units.
    pub cost: f64,
}

/// The configurations worth choosing for `scene` with its `edges` (none found: none, and the
/// scene's own shadows stand): every map and kernel whose atlas fits [`MAX_BUDGET_ATLAS`],
/// cheapest first, each kept only where it is predicted more accurate than every cheaper
/// one. The list runs from coarse to fine, so a later one always errs less.
pub(super) fn options(scene: &Scene, edges: &[ShadowEdge]) -> Vec<ShadowOption> {
    let (Some(settings), false) = (scene.shadows, edges.is_empty()) else {
        return Vec::new();
    };
    let views = settings.views(scene).len();
    let pixels = scene.size.0 as f64 * scene.size.1 as f64;
    let cost = super::shadow_cost();
    let mut all: Vec<ShadowOption> = maps(views)
        .flat_map(|n| {
            (super::shadow_model().iter()).map(move |m| ShadowOption {
                resolution: n,
                kernel: m.kernel,
                mse: m.mse(edges, n),
                cost: cost.frame_ms(views, n, m.kernel, pixels),
            })
        })
        .collect();
    all.sort_by(|a, b| a.cost.total_cmp(&b.cost).then(b.mse.total_cmp(&a.mse)));
    let mut front: Vec<ShadowOption> = Vec::new();
    for o in all {
        if front.last().is_none_or(|f| o.mse < f.mse) {
            front.push(o);
        }
    }
    front
}

/// The map sizes of [`SHADOW_MAPS`] whose atlas of `views` light views fits
/// [`MAX_BUDGET_ATLAS`]: the ones the budget chooses from and the bench measures.
pub fn maps(views: usize) -> impl Iterator<Item = u32> {
    let (across, down) = atlas_grid(views);
    SHADOW_MAPS
        .into_iter()
        .filter(move |&n| across.max(down) * n <= MAX_BUDGET_ATLAS)
}

/// `scene` with light `i` alone, casting: the colour its shadow takes away.
fn alone(scene: &Scene, i: usize) -> Scene {
    let mut one = scene.clone();
    one.lights = vec![scene.lights[i]];
    one.shadows = Some(Shadows {
        casters: u8::MAX,
        ..scene.shadows.unwrap_or_default()
    });
    one
}

/// Whether the camera sees world point `p`: nothing lies between it and the eye (for an
/// orthographic camera, the eye's plane).
fn seen(scene: &Scene, p: DVec3) -> bool {
    let toward = to_eye(scene, p).normalize_or_zero();
    let far = match scene.camera.ortho {
        Some(_) => (scene.camera.eye - p).dot(scene.camera.basis().2),
        None => (p - scene.camera.eye).length(),
    };
    let nudge = 1e-6 * (1.0 + far);
    let origin = p + toward * nudge;
    trace(scene, origin, toward).is_none_or(|(_, hit)| hit.distance >= far - 2.0 * nudge)
}

/// The view of light `i` whose map holds `p`: a point light's face by the major axis.
fn view_at(views: &[LightView], i: usize, p: DVec3) -> Option<&LightView> {
    (views.iter().filter(|v| v.light == i)).max_by(|a, b| {
        let along = |v: &LightView| match v.perspective {
            true => (p - v.eye).normalize_or_zero().dot(v.axis),
            false => 1.0,
        };
        along(a).total_cmp(&along(b))
    })
}
