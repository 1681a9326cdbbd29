//! The reference rasteriser: Vulkan's rules, in f64.
//!
//! Per triangle: object → clip space with the same camera maths as the GPU path (f64,
//! camera-relative); Sutherland–Hodgman clipping against the near (z ≤ w) and far (z ≥ 0)
//! planes — x and y need none, a guard band changes no coverage; viewport transform; coverage
//! of each pixel centre (x + 0.5, y + 0.5) by edge functions, a centre exactly on an edge
//! counting only for top and left edges; depth interpolated linearly in screen space and
//! tested GREATER against a buffer cleared to 0 (reversed-Z); attributes interpolated
//! perspective-correctly (weights divided by w, renormalised). Triangles without a face normal
//! are skipped in face modes, as the GPU path drops them there.
//!
//! Silhouettes are rasterised as strict lines (`strictLines`: a rectangle of the line's width
//! centred on the segment) after all surfaces, tested GREATER_OR_EQUAL without writing depth,
//! with the endpoints pulled 1% toward the eye as edge.vert does.

use glam::{DVec3, DVec4};

use super::geometry::{corners, edges, face_normal, View};
use super::{shade_fragment_lit, Casters, Lit, RefImage};
use crate::scene::Scene;
use crate::shading::Interpolation;

/// A vertex after clipping: clip position and weights of the original triangle's corners.
#[derive(Clone, Copy)]
struct ClipVertex {
    clip: DVec4,
    bary: DVec3,
}

/// Clips a convex polygon against `d(v) >= 0`.
fn clip_polygon(poly: &[ClipVertex], d: impl Fn(DVec4) -> f64) -> Vec<ClipVertex> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let (da, db) = (d(a.clip), d(b.clip));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            out.push(ClipVertex {
                clip: a.clip.lerp(b.clip, t),
                bary: a.bary.lerp(b.bary, t),
            });
        }
    }
    out
}

/// Screen-space vertex: framebuffer x, y; depth; 1/w; bary/w.
#[derive(Clone, Copy)]
struct ScreenVertex {
    x: f64,
    y: f64,
    z: f64,
    inv_w: f64,
    bary_w: DVec3,
}

fn to_screen(v: &ClipVertex, w: u32, h: u32) -> ScreenVertex {
    let inv_w = 1.0 / v.clip.w;
    ScreenVertex {
        x: (v.clip.x * inv_w + 1.0) * 0.5 * w as f64,
        y: (v.clip.y * inv_w + 1.0) * 0.5 * h as f64,
        z: v.clip.z * inv_w,
        inv_w,
        bary_w: v.bary * inv_w,
    }
}

/// Edge function of a→b at p: positive on the left of a→b in y-down coordinates.
fn edge(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> f64 {
    // Evaluated from the same end whichever way the edge is walked, so that the two triangles
    // sharing it get exactly opposite values: a point on it is then one triangle's by the fill
    // rule, never both (which a blended layer would show) nor neither.
    if (b.0, b.1) < (a.0, a.1) {
        return -edge(b, a, p);
    }
    (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)
}

/// Whether an edge a→b (of a triangle whose inside has `sign·edge > 0`) is a top or left
/// edge: its inward normal points right, or straight down (y grows downward).
fn top_left(a: (f64, f64), b: (f64, f64), sign: f64) -> bool {
    let (nx, ny) = (-(b.1 - a.1) * sign, (b.0 - a.0) * sign);
    nx > 0.0 || (nx == 0.0 && ny > 0.0)
}

/// One pixel centre a triangle covers: (pixel index, depth, perspective-correct corner
/// weights, how it covers it).
type Fragment = (usize, f64, [f64; 3], Cover);

/// How a triangle covers a pixel centre, given a margin of `m` pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Cover {
    /// Inside by the fill rule, and more than `m` from every edge.
    Inside,
    /// Inside by the fill rule, but within `m` of an edge: snapped to a coarser sub-pixel
    /// grid, the edge could pass on the other side.
    NearEdge,
    /// Outside by the fill rule, but within `m` of the triangle: it could be covered.
    Margin,
}

fn raster_triangle(v: [ScreenVertex; 3], width: u32, height: u32, margin: f64, mut emit: impl FnMut(Fragment)) {
    let p = v.map(|s| (s.x, s.y));
    let area = edge(p[0], p[1], p[2]);
    if area == 0.0 || !area.is_finite() {
        return;
    }
    let sign = area.signum();
    let lo = |k: usize| {
        p.iter()
            .map(|q| if k == 0 { q.0 } else { q.1 })
            .fold(f64::INFINITY, f64::min)
    };
    let hi = |k: usize| {
        p.iter()
            .map(|q| if k == 0 { q.0 } else { q.1 })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let x0 = (lo(0) - margin).floor().max(0.0) as i64;
    let x1 = (hi(0) + margin).ceil().min(width as f64) as i64;
    let y0 = (lo(1) - margin).floor().max(0.0) as i64;
    let y1 = (hi(1) + margin).ceil().min(height as f64) as i64;
    let edges = [(1, 2, 0), (2, 0, 1), (0, 1, 2)]; // (a, b, the corner opposite)
    let tl = edges.map(|(a, b, _)| top_left(p[a], p[b], sign));
    let length = edges.map(|(a, b, _)| ((p[b].0 - p[a].0).powi(2) + (p[b].1 - p[a].1).powi(2)).sqrt());
    for y in y0..y1 {
        for x in x0..x1 {
            let c = (x as f64 + 0.5, y as f64 + 0.5);
            let mut lambda = [0.0; 3];
            let (mut inside, mut nearest) = (true, f64::INFINITY);
            for (k, &(a, b, opposite)) in edges.iter().enumerate() {
                let e = edge(p[a], p[b], c) * sign;
                inside &= e > 0.0 || (e == 0.0 && tl[k]);
                // The centre's signed distance from the edge, in pixels (positive inside).
                nearest = nearest.min(e / length[k]);
                lambda[opposite] = e / (area * sign);
            }
            let cover = match (inside, nearest >= margin) {
                (true, true) => Cover::Inside,
                (true, false) => Cover::NearEdge,
                (false, _) if nearest >= -margin && margin > 0.0 => Cover::Margin,
                (false, _) => continue,
            };
            let z: f64 = (0..3).map(|i| lambda[i] * v[i].z).sum();
            let q: f64 = (0..3).map(|i| lambda[i] * v[i].inv_w).sum();
            let b: DVec3 = (0..3).map(|i| lambda[i] * v[i].bary_w).sum::<DVec3>() / q;
            emit((y as usize * width as usize + x as usize, z, b.to_array(), cover));
        }
    }
}

/// Rasterises and shades `scene` on the CPU.
pub fn rasterize(scene: &Scene) -> RefImage {
    rasterize_with_margin(scene, 0.0).strict
}

/// The reference with the looseness a GPU's sub-pixel snapping allows at edges.
#[derive(Clone, Debug)]
pub struct MarginImage {
    /// The image by the exact fill rule (what [`rasterize`] gives).
    pub strict: RefImage,
    /// Per pixel, where an edge within the margin makes it ambiguous: every colour the pixel
    /// may legitimately show. Walking the pixel's fragments from the nearest, each one within
    /// the margin of its triangle's edge (inside or out) may or may not be there, so each is a
    /// candidate and the walk goes on behind it; it stops at the first fragment covered by
    /// more than the margin, or else reaches the background. Empty where nothing is in doubt.
    pub alternatives: Vec<Vec<DVec3>>,
    /// Where the scene has shadows: the band around each shadow edge a shadow map may move
    /// it within, and the colours between which a pixel there may lie.
    pub shadows: Option<ShadowBands>,
}

/// The tolerance of a shadowed image (docs/shadows.md): a shadow map moves a shadow's edge by
/// up to its filter's reach in texels of the map. Within that band of an edge of the exact
/// shadow a pixel may show anything between its colour fully shadowed and fully lit;
/// outside it, what the strict image shows.
#[derive(Clone, Debug)]
pub struct ShadowBands {
    /// Per pixel: within the band of an edge of the exact shadow.
    pub band: Vec<bool>,
    /// Per pixel: its colour with every casting light's visibility 0 (the strict colour
    /// where nothing covers it).
    pub shadowed: Vec<DVec3>,
    /// Per pixel: its colour with every casting light's visibility 1.
    pub lit: Vec<DVec3>,
    /// The band's half-width in the maps, texels.
    pub reach: f64,
    /// Pixels a casting light does not reach (by the exact shadow rays).
    pub in_shadow: usize,
}

/// Every fragment of `object`'s triangles, in index order, as (pixel, depth, triangle, corner
/// weights, cover) on an image of `size`: clipped, rasterised with `margin`, face modes
/// skipping triangles without a face normal, alpha-masked fragments discarded.
fn fragments(
    object: &crate::scene::Object,
    view: &View,
    (w, h): (u32, u32),
    margin: f64,
    mut emit: impl FnMut(usize, f64, usize, [f64; 3], Cover),
) {
    let mesh = &object.mesh;
    let face = object.shading.interpolation == Interpolation::Face;
    for t in 0..mesh.indices.len() / 3 {
        let c = corners(mesh, t);
        if face && face_normal(c[0], c[1], c[2]).is_none() {
            continue;
        }
        let poly: Vec<ClipVertex> = (0..3)
            .map(|i| ClipVertex {
                clip: view.clip(view.relative(&object.transform, c[i])),
                bary: DVec3::AXES[i],
            })
            .collect();
        let poly = clip_polygon(&poly, |c| c.w - c.z); // near: z_ndc <= 1
        let poly = clip_polygon(&poly, |c| c.z); // far: z_ndc >= 0
        if poly.len() < 3 {
            continue;
        }
        let s: Vec<ScreenVertex> = poly.iter().map(|v| to_screen(v, w, h)).collect();
        for i in 1..s.len() - 1 {
            raster_triangle([s[0], s[i], s[i + 1]], w, h, margin, |(pixel, z, bary, cover)| {
                if !super::alpha_discards(object, t, bary) {
                    emit(pixel, z, t, bary, cover);
                }
            });
        }
    }
}

/// One fragment of a pixel's stack: depth, object, triangle, corner weights, how it covers.
type Layer = (f64, usize, usize, [f64; 3], Cover);

/// [`rasterize`], also telling which pixels an edge `margin` pixels away could flip, and to
/// what. Vertices snapped to 2^-subPixelPrecisionBits of a pixel move each edge by less than
/// that much, so that is the margin a device's own rasteriser may take.
pub fn rasterize_with_margin(scene: &Scene, margin: f64) -> MarginImage {
    // Skinned and morphed meshes in this frame's pose, in f64 from the raw weights and
    // matrices, without silhouettes (the GPU draws none on them: their edges are the rest
    // pose's).
    let posed;
    let scene = match scene.objects.iter().any(crate::scene::Object::deformed) {
        true => {
            posed = Scene {
                objects: (scene.objects.iter())
                    .map(|o| match o.deformed() {
                        true => crate::scene::Object {
                            mesh: o.posed_mesh(),
                            skin: None,
                            morph: None,
                            silhouettes: None,
                            ..o.clone()
                        },
                        false => o.clone(),
                    })
                    .collect(),
                ..scene.clone()
            };
            &posed
        }
        false => scene,
    };
    let (w, h) = scene.size;
    let n = w as usize * h as usize;
    let view = View::new(&scene.camera, w, h);
    let casters = Casters::of(scene);
    let shade_fragment = |scene, object, t, b| shade_fragment_lit(scene, object, t, b, Lit::Traced(&casters));
    type Winner = Option<(usize, usize, [f64; 3])>;
    let (mut depth, mut frag): (Vec<f64>, Vec<Winner>) = (vec![0.0; n], vec![None; n]);
    // Every fragment of every pixel with an edge within the margin somewhere in its stack.
    let mut stacks: Vec<Vec<Layer>> = vec![Vec::new(); n];
    for (k, object) in scene.objects.iter().enumerate() {
        if object.material.blend.is_some() {
            continue; // drawn over the opaque surfaces, below
        }
        fragments(object, &view, (w, h), margin, |pixel, z, t, bary, cover| {
            if cover != Cover::Margin && z > depth[pixel] {
                depth[pixel] = z;
                frag[pixel] = Some((k, t, bary));
            }
            if margin > 0.0 {
                stacks[pixel].push((z, k, t, bary, cover));
            }
        });
    }
    let bg = DVec3::new(
        scene.background[0] as f64,
        scene.background[1] as f64,
        scene.background[2] as f64,
    );
    let mut color: Vec<DVec3> = frag
        .iter()
        .map(|f| match f {
            Some((k, t, b)) => shade_fragment(scene, &scene.objects[*k], *t, *b),
            None => bg,
        })
        .collect();
    // Covered as the GPU's depth says: a blended surface writes none.
    let covered = frag.iter().map(Option::is_some).collect();
    // Blended objects back to front, each fragment in front of the opaque depth composited
    // over the colour so far, c a + dst (1 − a), depth not written (the GPU's blend state).
    for k in scene.blend_order() {
        let object = &scene.objects[k];
        fragments(object, &view, (w, h), 0.0, |pixel, z, t, bary, cover| {
            if cover != Cover::Margin && z > depth[pixel] {
                let a = super::blend_alpha(object, t, bary);
                color[pixel] = shade_fragment(scene, object, t, bary) * a + color[pixel] * (1.0 - a);
            }
        });
    }
    let shadows = scene.shadows.map(|_| shadow_bands(scene, &frag, &color, &casters));
    draw_silhouettes(scene, &view, &depth, &mut color);
    let alternatives = stacks
        .into_iter()
        .map(|mut stack| {
            if stack.iter().all(|f| f.4 == Cover::Inside) {
                return Vec::new();
            }
            stack.sort_by(|a, b| b.0.total_cmp(&a.0)); // nearest first (reversed-Z)
            let mut out = Vec::new();
            let mut certain = false;
            for (_, k, t, bary, cover) in stack {
                out.push(shade_fragment(scene, &scene.objects[k], t, bary));
                if cover == Cover::Inside {
                    certain = true;
                    break;
                }
            }
            if !certain {
                out.push(bg);
            }
            out
        })
        .collect();
    MarginImage {
        strict: RefImage {
            width: w,
            height: h,
            color,
            covered,
        },
        alternatives,
        shadows,
    }
}

/// The shadow bands of the opaque fragments `frag` (see [`ShadowBands`]). A shadow map
/// compares the receiver's own plane at each tap (shaders/common.glsl), so a pixel is in the
/// band when some point of its triangle's plane within the filter's reach of it in a light
/// view's map ([`crate::scene::Shadows::reach`] texels, Chebyshev) is reached by other lights
/// than its own point: sampled on a grid half a texel apart.
fn shadow_bands(
    scene: &Scene,
    frag: &[Option<(usize, usize, [f64; 3])>],
    strict: &[DVec3],
    casters: &Casters,
) -> ShadowBands {
    let settings = scene.shadows.unwrap_or_default();
    let views = settings.views(scene);
    let res = settings.resolution as f64;
    let reach = settings.reach();
    let lights = |p: DVec3| {
        let vis = casters.visibility(p);
        (0..crate::scene::MAX_LIGHTS)
            .filter(|&l| vis[l] >= 0.5)
            .fold(0u8, |m, l| m | 1 << l)
    };
    // A grid half a texel apart over the square, its outline first.
    let steps = (2.0 * reach / 0.5).ceil() as i32;
    let mut ring: Vec<(f64, f64)> = (0..=steps)
        .flat_map(|y| (0..=steps).map(move |x| (x, y)))
        .map(|(x, y)| {
            (
                reach * (2.0 * x as f64 / steps as f64 - 1.0),
                reach * (2.0 * y as f64 / steps as f64 - 1.0),
            )
        })
        .collect();
    ring.sort_by(|a, b| b.0.abs().max(b.1.abs()).total_cmp(&a.0.abs().max(a.1.abs())));
    let n = frag.len();
    let (mut band, mut shadowed, mut lit) = (vec![false; n], strict.to_vec(), strict.to_vec());
    let mut in_shadow = 0;
    for (i, f) in frag.iter().enumerate() {
        let Some((k, t, bary)) = *f else { continue };
        let object = &scene.objects[k];
        let [a, b, c] = corners(&object.mesh, t).map(|q| object.transform.transform_point3(q));
        let p = a * bary[0] + b * bary[1] + c * bary[2];
        let normal = face_normal(a, b, c).unwrap_or(DVec3::Z);
        let own = lights(p);
        in_shadow += (own != u8::MAX) as usize;
        shadowed[i] = shade_fragment_lit(scene, object, t, bary, Lit::Forced(0.0));
        lit[i] = shade_fragment_lit(scene, object, t, bary, Lit::Forced(1.0));
        // Where the point lies in each view that holds it; the plane's points `reach` texels
        // away there: the view's offset unprojected at the point's depth, slid along the
        // light's ray back onto the plane.
        // Where no light's visibility changes the colour (facing away from every casting
        // light), no shadow edge shows.
        let matters = (0..3).any(|c| (lit[i][c] - shadowed[i][c]).abs() > 1e-9);
        band[i] = matters
            && views.iter().any(|v| {
                let clip = v.view_proj * p.extend(1.0);
                let ndc = clip.truncate() / clip.w;
                if !(clip.w > 0.0 && ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0) {
                    return false;
                }
                let to_world = v.view_proj.inverse();
                let light = &scene.lights[v.light];
                ring.iter().any(|&(du, dv)| {
                    let moved = ndc + DVec3::new(2.0 * du / res, 2.0 * dv / res, 0.0);
                    let q = to_world.project_point3(moved);
                    let ray = light.toward(q);
                    let along = normal.dot(ray);
                    if along.abs() < 1e-3 {
                        return true; // the plane edge-on to the light: any texel may shadow it
                    }
                    let on_plane = q - ray * (normal.dot(q - p) / along);
                    lights(on_plane) != own
                })
            });
    }
    ShadowBands {
        band,
        shadowed,
        lit,
        reach,
        in_shadow,
    }
}

fn draw_silhouettes(scene: &Scene, view: &View, depth: &[f64], color: &mut [DVec3]) {
    let (w, h) = scene.size;
    let cam = &scene.camera;
    for object in &scene.objects {
        let Some(style) = object.silhouettes else { continue };
        let line_color = DVec3::new(style.color[0] as f64, style.color[1] as f64, style.color[2] as f64);
        let to_object = object.transform.inverse();
        let eye_object = to_object * cam.eye_vector(false);
        let half = style.width as f64 * 0.5;
        for e in edges(&object.mesh) {
            if !e.is_silhouette(eye_object) {
                continue;
            }
            // Pulled 1% of its distance toward the eye (edge.vert).
            let pull = |p: DVec3| view.clip(view.pulled(view.relative(&object.transform, p)));
            let (mut a, mut b) = (pull(e.a), pull(e.b));
            // Clip the segment to near and far.
            for d in [|c: DVec4| c.w - c.z, |c: DVec4| c.z] {
                let (da, db) = (d(a), d(b));
                if da < 0.0 && db < 0.0 {
                    a.w = f64::NAN;
                    break;
                }
                if da < 0.0 {
                    a = a.lerp(b, da / (da - db));
                } else if db < 0.0 {
                    b = a.lerp(b, da / (da - db));
                }
            }
            if a.w.is_nan() {
                continue;
            }
            let sa = to_screen(
                &ClipVertex {
                    clip: a,
                    bary: DVec3::ZERO,
                },
                w,
                h,
            );
            let sb = to_screen(
                &ClipVertex {
                    clip: b,
                    bary: DVec3::ZERO,
                },
                w,
                h,
            );
            let (dx, dy) = (sb.x - sa.x, sb.y - sa.y);
            let len = (dx * dx + dy * dy).sqrt();
            if len == 0.0 {
                continue;
            }
            let (ux, uy) = (dx / len, dy / len);
            let x0 = (sa.x.min(sb.x) - half).floor().max(0.0) as i64;
            let x1 = (sa.x.max(sb.x) + half).ceil().min(w as f64) as i64;
            let y0 = (sa.y.min(sb.y) - half).floor().max(0.0) as i64;
            let y1 = (sa.y.max(sb.y) + half).ceil().min(h as f64) as i64;
            for y in y0..y1 {
                for x in x0..x1 {
                    let (px, py) = (x as f64 + 0.5 - sa.x, y as f64 + 0.5 - sa.y);
                    let along = px * ux + py * uy;
                    let across = (-px * uy + py * ux).abs();
                    if along < 0.0 || along > len || across > half {
                        continue;
                    }
                    let z = sa.z + (sb.z - sa.z) * (along / len);
                    let i = y as usize * w as usize + x as usize;
                    if z >= depth[i] {
                        color[i] = line_color;
                    }
                }
            }
        }
    }
}
