//! The CPU reference: the lecture's equations evaluated in f64, independently of the shaders.
//!
//! Nothing here is shared with the GPU path but the scene data: the transforms, the camera's
//! projection and rays, face normals, centroids and silhouette adjacency are the reference's
//! own (`geometry`), computed from the scene's raw numbers. What stays shared on purpose is
//! the mesh data itself, vertex normals included (a loader's averaged normals are the mesh's
//! input here, as in the lecture; `mesh::vertex_normals` has its own hand-derived tests).
//! - [`rasterize`] is a rasteriser that follows Vulkan's rules (pixel centres at +0.5, a
//!   top-left fill rule, near/far clipping, perspective-correct interpolation, the reversed-Z
//!   GREATER depth test, strict wide lines for silhouettes) and shades every covered pixel in
//!   f64: the image the GPU should produce from the same tessellated meshes.
//! - [`exact`] shades the implicit surfaces (sphere, torus) the meshes approximate, with exact
//!   positions and normals at every pixel centre: what tessellated renders converge to.
//! - [`shade_fragment`] evaluates an object's shading mode at a surface point the way each mode
//!   defines it: face modes at the triangle's centroid with its face normal, vertex modes at
//!   the corners then interpolated, pixel modes with the interpolated, renormalised normal.

mod exact;
mod geometry;
mod raster;

pub use exact::{exact, exact_supersampled, exact_surface, Implicit};
pub use raster::{rasterize, rasterize_with_margin, MarginImage, ShadowBands};

use glam::{DMat3, DVec2, DVec3, DVec4};

use crate::mesh::Mesh;
use crate::scene::{shadows::casts_shadow, Object, Scene, Texture, MAX_LIGHTS};
use crate::shading::{Interpolation, Model};

/// Where a ray met a mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Index of the triangle.
    pub triangle: usize,
    /// Distance along the (unit) ray.
    pub distance: f64,
    /// Barycentric weights of the triangle's three corners.
    pub bary: [f64; 3],
}

/// The nearest triangle of `mesh` (placed in the world by `object_to_world`) hit by the ray
/// from `origin` along unit `dir` (world space), by Möller–Trumbore in f64.
pub fn ray_cast(mesh: &Mesh, object_to_world: &glam::DMat4, origin: DVec3, dir: DVec3) -> Option<Hit> {
    hits(mesh, object_to_world, origin, dir).min_by(|a, b| a.distance.total_cmp(&b.distance))
}

/// Every triangle of `mesh` the ray meets ahead of `origin` (distance > 0).
fn hits<'a>(
    mesh: &'a Mesh,
    object_to_world: &'a glam::DMat4,
    origin: DVec3,
    dir: DVec3,
) -> impl Iterator<Item = Hit> + 'a {
    let world = |i: usize| object_to_world.transform_point3(mesh.position(i));
    (0..mesh.triangle_count()).filter_map(move |t| {
        let [a, b, c] = mesh.triangle(t).map(world);
        let (e1, e2) = (b - a, c - a);
        let p = dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-300 {
            return None;
        }
        let s = origin - a;
        let u = s.dot(p) / det;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(e1);
        let v = dir.dot(q) / det;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let distance = e2.dot(q) / det;
        (distance > 0.0).then_some(Hit {
            triangle: t,
            distance,
            bary: [1.0 - u - v, u, v],
        })
    })
}

/// The objects that cast shadows in a scene, each with a bounding sphere in the world that a
/// shadow ray must pass through to be blocked by it.
pub struct Casters<'a> {
    scene: &'a Scene,
    spheres: Vec<(&'a Object, DVec3, f64)>,
}

impl<'a> Casters<'a> {
    /// The casters of `scene` (none without shadows).
    pub fn of(scene: &'a Scene) -> Casters<'a> {
        let spheres = (scene.objects.iter())
            .filter(|o| scene.shadows.is_some() && casts_shadow(o))
            .map(|o| {
                let (lo, hi) = o.mesh.bounds();
                let centre = (lo + hi) * 0.5;
                let world = o.transform.transform_point3(centre);
                let m = glam::DMat3::from_mat4(o.transform);
                let stretch = [m.x_axis, m.y_axis, m.z_axis]
                    .map(|a| a.length())
                    .into_iter()
                    .fold(0.0, f64::max);
                (o, world, (hi - centre).length() * stretch * (1.0 + 1e-9))
            })
            .collect();
        Casters { scene, spheres }
    }

    /// Per light, how much of it reaches world point `p`: 0 where a casting object lies
    /// between the point and a casting light (ahead of the point by more than its own
    /// rounding, short of a point or spot light's position), else 1. Lights that cast no
    /// shadow, and every light of a scene without shadows, reach every point.
    pub fn visibility(&self, p: DVec3) -> [f64; MAX_LIGHTS] {
        let mut vis = [1.0; MAX_LIGHTS];
        let Some(shadows) = self.scene.shadows else { return vis };
        let t_min = 1e-9 * (1.0 + p.length() * 1e-3);
        for (i, light) in self.scene.lights.iter().enumerate().filter(|(i, _)| shadows.casts(*i)) {
            let dir = light.toward(p);
            let reach = light.position().map_or(f64::INFINITY, |q| (q - p).length() - t_min);
            let blocked = self.spheres.iter().any(|&(o, centre, radius)| {
                // The ray's closest approach to the sphere's centre, ahead of the point.
                let along = (centre - p).dot(dir).max(0.0);
                let passes = (p + dir * along - centre).length_squared() <= radius * radius;
                passes && hits(&o.mesh, &o.transform, p, dir).any(|h| h.distance > t_min && h.distance < reach)
            });
            if blocked {
                vis[i] = 0.0;
            }
        }
        vis
    }
}

/// Toward the eye from world point `p` (not normalised): to the eye point of a perspective
/// camera, along the view axis of an orthographic one.
pub(crate) fn to_eye(scene: &Scene, p: DVec3) -> DVec3 {
    let e = scene.camera.eye_vector(false);
    e.truncate() - e.w * p
}

/// The lighting equation of `model` at world point `p` with unit normal `n`, summed over the
/// scene's lights, before any texture and before clamping, with c_r the material's times
/// `tint`, the vertex colour (1 where the mesh has none; the lecture's shader, which has no
/// c_r, is multiplied by it; a glTF metal's highlight colour scales with it too): the f64 twin of `shade()` in shaders/common.glsl (Gooch blends
/// by the first light and adds every light's highlight).
pub fn shade(scene: &Scene, object: &Object, model: Model, n: DVec3, p: DVec3, tint: DVec3) -> DVec3 {
    shade_shadowed(scene, object, model, n, p, tint, &[1.0; MAX_LIGHTS])
}

/// [`shade`] with light i's direct terms times `vis[i]`, its visibility: a shadow leaves the
/// ambient term, the lecture's 0.1 c_l, and in Gooch moves a lit point's blend to the
/// terminator's (n · l taken as vis n · l where positive), as shaders/common.glsl does.
pub fn shade_shadowed(
    scene: &Scene,
    object: &Object,
    model: Model,
    n: DVec3,
    p: DVec3,
    tint: DVec3,
    vis: &[f64; MAX_LIGHTS],
) -> DVec3 {
    let m = &object.material;
    let v3 = |c: [f32; 3]| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64);
    let surface = Surface {
        cr: v3(m.color) * tint,
        cs: v3(m.specular) + v3(m.metal_tint) * (tint - DVec3::ONE),
        p: m.shininess as f64,
        ao: 1.0,
        tint,
        vis: *vis,
    };
    shade_surface(scene, object, model, n, p, &surface)
}

/// What the lighting equations read of a surface point: c_r, the highlight colour, the
/// exponent, the ambient term's factor (occlusion) and the tint the lecture's shader takes.
pub struct Surface {
    /// c_r.
    pub cr: DVec3,
    /// The highlight colour.
    pub cs: DVec3,
    /// The Phong exponent.
    pub p: f64,
    /// Multiplies c_a.
    pub ao: f64,
    /// Multiplies the lecture's shader (a vertex colour).
    pub tint: DVec3,
    /// Per light, how much of it reaches the point (see [`shade_shadowed`]).
    pub vis: [f64; MAX_LIGHTS],
}

/// [`shade`] for a surface given point by point (a glTF material's maps).
pub fn shade_surface(scene: &Scene, object: &Object, model: Model, n: DVec3, p: DVec3, s: &Surface) -> DVec3 {
    let m = &object.material;
    let v3 = |c: [f32; 3]| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64);
    let (cr, cs, tint) = (s.cr, s.cs, s.tint);
    let ca = v3(scene.ambient) * s.ao;
    let e = to_eye(scene, p).try_normalize().unwrap_or(n);
    let pw = s.p;
    let (mut diffuse, mut highlight, mut lecture) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    let mut gooch_t = 0.5;
    for (i, light) in scene.lights.iter().enumerate() {
        let cl = v3(light.color()) * light.attenuation(p);
        let l = light.toward(p).try_normalize().unwrap_or(n);
        let nl = n.dot(l);
        let v = s.vis.get(i).copied().unwrap_or(1.0);
        if i == 0 {
            gooch_t = (1.0 + if nl > 0.0 { v * nl } else { nl }) * 0.5;
        }
        let direct = cl * v;
        diffuse += direct * nl.max(0.0);
        let spec = |x: f64, power: f64| if x > 0.0 { x.powf(power) } else { 0.0 };
        if nl > 0.0 {
            let r = -l + 2.0 * nl * n;
            match model {
                Model::BlinnPhong => highlight += direct * spec((e + l).try_normalize().unwrap_or(n).dot(n), pw),
                Model::Lecture => lecture += 0.5 * spec(e.dot(r), 32.0) * direct,
                _ => highlight += direct * spec(e.dot(r), pw),
            }
        }
        lecture += 0.1 * cl + nl.max(0.0) * direct;
    }
    let lambert = cr * (ca + diffuse);
    match model {
        Model::Lambert => lambert,
        Model::Phong | Model::BlinnPhong => lambert + cs * highlight,
        Model::Gooch => {
            let g = &m.gooch;
            let cool = DVec3::new(0.0, 0.0, g.b as f64) + g.alpha as f64 * cr;
            let warm = DVec3::new(g.y as f64, g.y as f64, 0.0) + g.beta as f64 * cr;
            cool.lerp(warm, gooch_t) + cs * highlight
        }
        Model::Lecture => lecture * tint,
        Model::Unlit => cr,
    }
}

/// Bilinear filtering with repeat addressing, texel centres at +0.5 (Vulkan's LINEAR filter
/// on one mip level), as linear RGB in [0, 1].
pub fn sample_bilinear(t: &Texture, uv: DVec2) -> DVec3 {
    filtered(t, uv).truncate()
}

/// Whether textured `object` discards the point of `triangle` with barycentric weights
/// `bary`: its texture alpha there, filtered as [`sample_bilinear`] filters colour (alpha is
/// never sRGB), is below the material's cutoff.
pub fn alpha_discards(object: &Object, triangle: usize, bary: [f64; 3]) -> bool {
    let m = &object.material;
    let (Some(cutoff), Some(t), Some(uv), true) = (
        m.alpha_cutoff,
        &m.texture,
        &object.mesh.texcoords,
        object.shading.textured,
    ) else {
        return false;
    };
    let st: DVec2 = (object.mesh.triangle(triangle).iter())
        .zip(bary)
        .map(|(&i, w)| w * DVec2::new(uv[i][0] as f64, uv[i][1] as f64))
        .sum();
    filtered(t, st).w < cutoff as f64
}

/// The alpha blended `object` covers the point of `triangle` at barycentric weights `bary`
/// with: its material's, times its texture's alpha there where it is textured (filtered as
/// [`alpha_discards`] filters it); 1 for an opaque object.
pub fn blend_alpha(object: &Object, triangle: usize, bary: [f64; 3]) -> f64 {
    let m = &object.material;
    let Some(alpha) = m.blend else { return 1.0 };
    let (Some(t), true) = (&m.texture, object.shading.textured) else {
        return alpha as f64;
    };
    let corners = object.mesh.triangle(triangle);
    alpha as f64 * filtered(t, texcoord(&object.mesh, corners, bary)).w
}

/// Level 0 of the texture, bilinear (or nearest, where its magnification filter is), with
/// its addressing: RGB decoded from sRGB per texel where the texture is sRGB, alpha linear.
/// Mip levels are not modelled: references compare magnified or 1:1 textures.
fn filtered(t: &Texture, uv: DVec2) -> DVec4 {
    // An sRGB texture is decoded per texel, before filtering, as Vulkan's sRGB formats are.
    let texel = |x: f64, y: f64| {
        let c = t.texel(x as i64, y as i64);
        let decode = |v: u8| match t.srgb {
            true => crate::metrics::srgb_decode(v as f64 / 255.0),
            false => v as f64 / 255.0,
        };
        DVec4::new(decode(c[0]), decode(c[1]), decode(c[2]), c[3] as f64 / 255.0)
    };
    if t.sampling.nearest_mag {
        return texel((uv.x * t.width as f64).floor(), (uv.y * t.height as f64).floor());
    }
    let x = uv.x * t.width as f64 - 0.5;
    let y = uv.y * t.height as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let top = texel(x0, y0).lerp(texel(x0 + 1.0, y0), fx);
    let bottom = texel(x0, y0 + 1.0).lerp(texel(x0 + 1.0, y0 + 1.0), fx);
    top.lerp(bottom, fy)
}

/// The colour `object`'s shading mode gives the surface point `hit` (from [`ray_cast`] with
/// the object's transform), clamped to [0, 1] as a UNORM attachment stores it.
pub fn shade_hit(scene: &Scene, object: &Object, hit: &Hit) -> DVec3 {
    shade_fragment(scene, object, hit.triangle, hit.bary)
}

/// The colour `object`'s shading mode gives the point of `triangle` with barycentric weights
/// `bary` (perspective-correct), clamped to [0, 1], its shadows traced to every light.
pub fn shade_fragment(scene: &Scene, object: &Object, triangle: usize, bary: [f64; 3]) -> DVec3 {
    shade_fragment_lit(scene, object, triangle, bary, Lit::Traced(&Casters::of(scene)))
}

/// How a shaded point learns how much of each light reaches it.
#[derive(Clone, Copy)]
pub enum Lit<'a> {
    /// A shadow ray to each casting light, against these casters.
    Traced(&'a Casters<'a>),
    /// Every casting light's visibility this (0: all in shadow, 1: all lit).
    Forced(f64),
}

/// [`shade_fragment`], the visibility at the point as `lit` says. Every mode takes it at the
/// fragment's own point: a face or vertex mode's colour is lit per face or per vertex, and
/// each light's share of it is then multiplied by the light's visibility at the fragment.
pub fn shade_fragment_lit(scene: &Scene, object: &Object, triangle: usize, bary: [f64; 3], lit: Lit) -> DVec3 {
    let hit = Hit {
        triangle,
        distance: 0.0,
        bary,
    };
    let mesh = &object.mesh;
    let m = object.transform;
    let nm: DMat3 = geometry::normal_matrix(&m).unwrap_or(DMat3::IDENTITY);
    let corners = mesh.triangle(hit.triangle);
    let world_n = |n: DVec3| (nm * n).try_normalize().unwrap_or(DVec3::Z);
    let vertex_n = |i: usize| {
        let n = mesh.normals[i];
        world_n(DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64))
    };
    let point = |i: usize| m.transform_point3(mesh.position(i));
    let model = object.shading.model;
    let v3 = |c: [f32; 3]| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64);
    // The vertex colour of vertex i, 1 where the mesh has none.
    let tint = |i: usize| mesh.colors.as_ref().map_or(DVec3::ONE, |c| v3(c[i]));
    let at: DVec3 = corners.iter().zip(hit.bary).map(|(&i, w)| w * point(i)).sum();
    let vis = match (lit, scene.shadows) {
        (_, None) => [1.0; MAX_LIGHTS],
        (Lit::Traced(casters), Some(_)) => casters.visibility(at),
        (Lit::Forced(v), Some(s)) => std::array::from_fn(|i| if s.casts(i) { v } else { 1.0 }),
    };
    let shade = |scene, object, model, n, p, tint| shade_shadowed(scene, object, model, n, p, tint, &vis);
    let mut c = match object.shading.interpolation {
        Interpolation::Face => {
            let [a, b, c] = geometry::corners(mesh, hit.triangle);
            let n = geometry::face_normal(a, b, c).map(world_n).unwrap_or(DVec3::Z);
            // Lit at the centroid, with the colour there: the corners' mean.
            let mean = corners.iter().map(|&i| tint(i)).sum::<DVec3>() / 3.0;
            shade(scene, object, model, n, m.transform_point3((a + b + c) / 3.0), mean)
        }
        Interpolation::Vertex => corners
            .iter()
            .zip(hit.bary)
            .map(|(&i, w)| w * shade(scene, object, model, vertex_n(i), point(i), tint(i)))
            .sum(),
        Interpolation::Pixel => {
            let n: DVec3 = corners.iter().zip(hit.bary).map(|(&i, w)| w * vertex_n(i)).sum();
            let p: DVec3 = corners.iter().zip(hit.bary).map(|(&i, w)| w * point(i)).sum();
            // Normals that cancel fall back, as the GPU's do, to the triangle's own normal
            // turned toward the eye, and to the eye itself for a triangle seen edge-on.
            let n = n.try_normalize().unwrap_or_else(|| {
                let to_eye = to_eye(scene, p).try_normalize().unwrap_or(DVec3::Z);
                let [a, b, c] = corners.map(point);
                let g = (b - a).cross(c - a).try_normalize().unwrap_or(to_eye);
                if g.dot(to_eye) < 0.0 {
                    -g
                } else {
                    g
                }
            });
            let n = match (object.normal_mapped(), &object.material.normal_map, &mesh.tangents) {
                (true, Some(map), Some(t)) => {
                    // The tangent carried by the model matrix (it lies in the surface); under a
                    // mirror n × T turns against the carried bitangent, so w takes its sign.
                    let t: DVec4 = (corners.iter().zip(hit.bary))
                        .map(|(&i, w)| w * DVec4::from_array(t[i].map(f64::from)))
                        .sum();
                    let mirrored = glam::DMat3::from_mat4(m).determinant().signum();
                    let t = m.transform_vector3(t.truncate()).extend(t.w * mirrored);
                    perturbed(
                        n,
                        t,
                        filtered(&map.texture, texcoord(mesh, corners, hit.bary)).truncate(),
                        map.scale,
                    )
                }
                _ => n,
            };
            let colour: DVec3 = corners.iter().zip(hit.bary).map(|(&i, w)| w * tint(i)).sum();
            let material = &object.material;
            if let (true, Some(maps), Some(t)) = (object.material_mapped(), &material.maps, &material.texture) {
                let uv = texcoord(mesh, corners, hit.bary);
                let base = v3(maps.base) * filtered(t, uv).truncate() * colour;
                let surface = Surface {
                    vis,
                    ..mapped_surface(base, maps, uv)
                };
                let c = shade_surface(scene, object, model, n, p, &surface);
                let glow = v3(material.emissive) * filtered(&maps.emissive, uv).truncate();
                return (c + glow).clamp(DVec3::ZERO, DVec3::ONE);
            }
            shade(scene, object, model, n, p, colour)
        }
    };
    if object.shading.textured {
        if let (Some(t), Some(_)) = (&object.material.texture, &mesh.texcoords) {
            c *= sample_bilinear(t, texcoord(mesh, corners, hit.bary));
        }
    }
    (c + v3(object.material.emissive)).clamp(DVec3::ZERO, DVec3::ONE)
}

/// The surface a glTF material's maps give at texture coordinates `uv`, for base colour
/// `base` (factor × texture × vertex colour): metallic and roughness their factors times B and
/// G, c_r = base (1 − metallic), F0 = mix(0.04, base, metallic), p = 2/α² − 2 with
/// α = roughness² (at least 10⁻⁴), p within 1..=10⁴, and c_a times the occlusion map's R.
fn mapped_surface(base: DVec3, maps: &crate::scene::MaterialMaps, uv: DVec2) -> Surface {
    let mr = filtered(&maps.metal_roughness, uv);
    let metal = (maps.metallic as f64 * mr.z).clamp(0.0, 1.0);
    let rough = (maps.roughness as f64 * mr.y).clamp(0.0, 1.0);
    let alpha = (rough * rough).max(1e-4);
    Surface {
        cr: base * (1.0 - metal),
        cs: DVec3::splat(0.04).lerp(base, metal),
        p: (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 1e4),
        ao: filtered(&maps.occlusion, uv).x,
        tint: DVec3::ONE,
        vis: [1.0; MAX_LIGHTS],
    }
}

/// The texture coordinates at barycentric weights `bary` of the triangle with `corners`
/// (0 where the mesh has none).
fn texcoord(mesh: &Mesh, corners: [usize; 3], bary: [f64; 3]) -> DVec2 {
    let Some(uv) = &mesh.texcoords else {
        return DVec2::ZERO;
    };
    (corners.iter().zip(bary))
        .map(|(&i, w)| w * DVec2::new(uv[i][0] as f64, uv[i][1] as f64))
        .sum()
}

/// Unit normal `n` turned by a normal map's filtered texel `rgb` (linear, in [0, 1]) in the
/// frame of `tangent` (xyz in the world, w the bitangent's sign), its x and y scaled by
/// `scale`: the tangent made perpendicular to n, B = w (n × T), m = 2 rgb − 1. A tangent
/// along n leaves n unchanged.
pub fn perturbed(n: DVec3, tangent: DVec4, rgb: DVec3, scale: f32) -> DVec3 {
    let t = tangent.truncate();
    let Some(t) = (t - n * n.dot(t)).try_normalize() else {
        return n;
    };
    let b = n.cross(t) * if tangent.w < 0.0 { -1.0 } else { 1.0 };
    let m = rgb * 2.0 - DVec3::ONE;
    let s = scale as f64;
    (t * (m.x * s) + b * (m.y * s) + n * m.z).try_normalize().unwrap_or(n)
}

/// An image computed on the CPU in f64.
#[derive(Clone, Debug)]
pub struct RefImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear colour in [0, 1] per pixel, rows top to bottom.
    pub color: Vec<DVec3>,
    /// Whether a surface (not the background) covers the pixel.
    pub covered: Vec<bool>,
}

impl RefImage {
    /// The image as a UNORM attachment would store it: round(255 c) per channel.
    pub fn to_rgb8(&self) -> image::RgbImage {
        crate::metrics::to_rgb8(self.width, self.height, &self.color)
    }
}

/// What the reference sees at the centre of pixel (x, y): the nearest object's hit, if any.
pub fn trace_pixel(scene: &Scene, x: u32, y: u32) -> Option<(usize, Hit)> {
    let (w, h) = scene.size;
    let (origin, dir) = geometry::View::new(&scene.camera, w, h).ray(x as f64 + 0.5, y as f64 + 0.5, w, h);
    trace(scene, origin, dir)
}

/// The nearest object's hit along a world ray.
pub fn trace(scene: &Scene, origin: DVec3, dir: DVec3) -> Option<(usize, Hit)> {
    scene
        .objects
        .iter()
        .enumerate()
        .filter_map(|(k, o)| ray_cast(&o.mesh, &o.transform, origin, dir).map(|h| (k, h)))
        .min_by(|a, b| a.1.distance.total_cmp(&b.1.distance))
}

/// The error figures of one frame against a reference: over all pixels against `boxed`
/// (box-filtered, what a viewer sees) and, where the frame carries its coverage (one sample),
/// over the pixels both cover against `centre`'s values at the pixel centres: the shading
/// error alone.
pub fn frame_error(
    frame: &crate::Frame,
    boxed: &RefImage,
    centre: &RefImage,
) -> (crate::metrics::ErrorStats, Option<crate::metrics::ErrorStats>) {
    let actual = crate::metrics::to_linear(&frame.to_rgb8());
    let all = crate::metrics::error_stats(frame.width, frame.height, &actual, &boxed.color, None);
    let shading = frame.covered.as_ref().map(|c| {
        crate::metrics::error_stats(
            frame.width,
            frame.height,
            &actual,
            &centre.color,
            Some((c, &centre.covered)),
        )
    });
    (all, shading)
}
