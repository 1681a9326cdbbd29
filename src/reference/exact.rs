//! The exact ground truth: the surfaces the meshes approximate, shaded at every pixel centre.
//!
//! A procedural sphere is the unit sphere, a torus the implicit torus (|p_xz| − R)² + y² = r²;
//! cubes and planes are exact as meshes (their vertex normals are their face normals). For
//! each pixel centre the world ray is carried into object space by the inverse transform,
//! intersected exactly (a quadratic for the sphere, sphere tracing on the torus's exact
//! distance function refined by bisection to 1e-13), and shaded with the object's lighting
//! model at the exact point with the exact normal and exact texture coordinates. Where a
//! lighting equation is evaluated (face, vertex, pixel) does not apply: this is the limit all
//! three approach as triangles shrink. Where the scene asks for shadows, each shaded point
//! sends a shadow ray to every casting light against the casters' exact surfaces.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};

use super::{ray_cast, sample_bilinear, shade_shadowed, RefImage};
use crate::mesh::{TORUS_MAJOR, TORUS_MINOR};
use crate::scene::shadows::casts_shadow;
use crate::scene::{MeshSource, Object, Scene, MAX_LIGHTS};

/// A surface with an exact description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Implicit {
    /// The unit sphere.
    Sphere,
    /// The torus of [`TORUS_MAJOR`] and [`TORUS_MINOR`] around Y.
    Torus,
    /// The mesh itself is exact (flat faces with face normals: cube, plane).
    Mesh,
}

/// The exact surface behind `object`'s mesh, or `None` (an OBJ approximates nothing known).
pub fn exact_surface(object: &Object) -> Option<Implicit> {
    match object.source {
        MeshSource::Sphere { .. } => Some(Implicit::Sphere),
        MeshSource::Torus { .. } => Some(Implicit::Torus),
        MeshSource::Cube | MeshSource::Plane => Some(Implicit::Mesh),
        MeshSource::File(_) => None,
    }
}

/// An exact hit in object space: ray parameter, point, unit normal, texture coordinates.
struct ExactHit {
    t: f64,
    normal: DVec3,
    point: DVec3,
    uv: Option<DVec2>,
}

fn torus_distance(p: DVec3) -> f64 {
    let q = DVec2::new(DVec2::new(p.x, p.z).length() - TORUS_MAJOR, p.y);
    q.length() - TORUS_MINOR
}

fn intersect(object: &Object, surface: Implicit, o: DVec3, d: DVec3) -> Option<ExactHit> {
    match surface {
        Implicit::Sphere => {
            // |o + t d|² = 1
            let (a, b, c) = (d.dot(d), 2.0 * o.dot(d), o.dot(o) - 1.0);
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 {
                return None;
            }
            let sq = disc.sqrt();
            // The numerically stable pair of roots.
            let q = -0.5 * (b + b.signum() * sq);
            let (t0, t1) = (q / a, c / q);
            let t = [t0.min(t1), t0.max(t1)].into_iter().find(|&t| t > 0.0)?;
            let p = o + d * t;
            let n = p.normalize();
            let uv = DVec2::new(
                n.x.atan2(n.z).rem_euclid(2.0 * PI) / (2.0 * PI),
                n.y.clamp(-1.0, 1.0).acos() / PI,
            );
            Some(ExactHit {
                t,
                normal: n,
                point: p,
                uv: Some(uv),
            })
        }
        Implicit::Torus => {
            let dl = d.length();
            let dir = d / dl;
            // Enter the bounding sphere, then step by the exact distance (never overshoots).
            let r = TORUS_MAJOR + TORUS_MINOR;
            let (b, c) = (o.dot(dir), o.dot(o) - r * r);
            let disc = b * b - c;
            if disc < 0.0 {
                return None;
            }
            let (enter, exit) = (-b - disc.sqrt(), -b + disc.sqrt());
            if exit <= 0.0 {
                return None;
            }
            let mut s = enter.max(0.0);
            let mut hit = None;
            for _ in 0..20_000 {
                let dist = torus_distance(o + dir * s);
                if dist < 1e-9 {
                    hit = Some(s);
                    break;
                }
                s += dist;
                if s > exit {
                    return None;
                }
            }
            // Bisect the sign change of the distance between just before and just after.
            let s = hit?;
            let (mut lo, mut hi) = ((s - 1e-6).max(0.0), s + 1e-6);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if torus_distance(o + dir * mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let s = 0.5 * (lo + hi);
            let p = o + dir * s;
            let ring = DVec3::new(p.x, 0.0, p.z).normalize_or_zero() * TORUS_MAJOR;
            let n = (p - ring).normalize();
            let phi = p.x.atan2(p.z).rem_euclid(2.0 * PI);
            let theta =
                p.y.atan2(DVec2::new(p.x, p.z).length() - TORUS_MAJOR)
                    .rem_euclid(2.0 * PI);
            Some(ExactHit {
                t: s / dl,
                normal: n,
                point: p,
                uv: Some(DVec2::new(phi / (2.0 * PI), theta / (2.0 * PI))),
            })
        }
        Implicit::Mesh => {
            let mesh = &object.mesh;
            let hit = ray_cast(mesh, &glam::DMat4::IDENTITY, o, d)?;
            let [a, b, c] = super::geometry::corners(mesh, hit.triangle);
            let n = super::geometry::face_normal(a, b, c)?;
            let corners = mesh.triangle(hit.triangle);
            let point: DVec3 = corners.iter().zip(hit.bary).map(|(&i, w)| w * mesh.position(i)).sum();
            let uv = mesh.texcoords.as_ref().map(|uv| {
                corners
                    .iter()
                    .zip(hit.bary)
                    .map(|(&i, w)| w * DVec2::new(uv[i][0] as f64, uv[i][1] as f64))
                    .sum()
            });
            Some(ExactHit {
                t: hit.distance,
                normal: n,
                point,
                uv,
            })
        }
    }
}

/// The exact image of `scene`, or `None` when an object has no exact surface (an OBJ).
/// Silhouettes are not drawn: the ground truth is of the shading alone.
pub fn exact(scene: &Scene) -> Option<RefImage> {
    exact_supersampled(scene, 1)
}

/// The exact image averaged over `n × n` stratified points per pixel (n = 1: the centre): the
/// box-filtered image that antialiasing converges to. Coverage is that of the centre.
pub fn exact_supersampled(scene: &Scene, n: u32) -> Option<RefImage> {
    let surfaces: Vec<Implicit> = scene.objects.iter().map(exact_surface).collect::<Option<_>>()?;
    let inverses: Vec<_> = scene.objects.iter().map(|o| o.transform.inverse()).collect();
    let normal_matrices: Vec<_> = scene
        .objects
        .iter()
        .map(|o| super::geometry::normal_matrix(&o.transform))
        .collect::<Option<_>>()?;
    let (w, h) = scene.size;
    let cam = &scene.camera;
    let view = super::geometry::View::new(cam, w, h);
    let bg = DVec3::new(
        scene.background[0] as f64,
        scene.background[1] as f64,
        scene.background[2] as f64,
    );
    let mut color = Vec::with_capacity(w as usize * h as usize);
    let mut covered = Vec::with_capacity(color.capacity());
    let n = n.max(1);
    // The nearest exact hit along a world ray, as (object, hit).
    let nearest = |origin: DVec3, dir: DVec3, objects: &mut dyn Iterator<Item = usize>| -> Option<(usize, ExactHit)> {
        let mut best: Option<(usize, ExactHit)> = None;
        for k in objects {
            let inv = inverses[k];
            let (o, d) = (inv.transform_point3(origin), inv.transform_vector3(dir));
            if let Some(hit) = intersect(&scene.objects[k], surfaces[k], o, d) {
                if best.as_ref().is_none_or(|(_, b)| hit.t < b.t) {
                    best = Some((k, hit));
                }
            }
        }
        best
    };
    let casters: Vec<usize> = (0..scene.objects.len())
        .filter(|&k| scene.shadows.is_some() && casts_shadow(&scene.objects[k]))
        .collect();
    // Per light, whether it reaches world point p with unit normal n: a shadow ray against the
    // casters' exact surfaces, short of a positional light. It starts a hair off the surface
    // on the light's side: the torus's sphere tracing would otherwise meet its own surface
    // where it starts.
    let visibility = |p: DVec3, n: DVec3| -> [f64; MAX_LIGHTS] {
        let mut vis = [1.0; MAX_LIGHTS];
        let Some(shadows) = scene.shadows else { return vis };
        let lift = 1e-7 * (1.0 + p.length());
        for (i, light) in scene.lights.iter().enumerate().filter(|(i, _)| shadows.casts(*i)) {
            let dir = light.toward(p);
            let origin = p + n * lift.copysign(n.dot(dir));
            let reach = light.position().map_or(f64::INFINITY, |q| (q - origin).length());
            if nearest(origin, dir, &mut casters.iter().copied()).is_some_and(|(_, h)| h.t < reach) {
                vis[i] = 0.0;
            }
        }
        vis
    };
    let shade_ray = |(origin, dir): (DVec3, DVec3)| -> Option<DVec3> {
        let (k, hit) = nearest(origin, dir, &mut (0..scene.objects.len()))?;
        let object = &scene.objects[k];
        let n = (normal_matrices[k] * hit.normal).normalize();
        let p = object.transform.transform_point3(hit.point);
        // The exact solids carry no vertex colours.
        let vis = visibility(p, n);
        let mut c = shade_shadowed(scene, object, object.shading.model, n, p, DVec3::ONE, &vis);
        if object.shading.textured {
            if let (Some(t), Some(uv)) = (&object.material.texture, hit.uv) {
                c *= sample_bilinear(t, uv);
            }
        }
        let e = object.material.emissive.map(f64::from);
        Some((c + DVec3::from_array(e)).clamp(DVec3::ZERO, DVec3::ONE))
    };
    for y in 0..h {
        for x in 0..w {
            let centre = shade_ray(view.ray(x as f64 + 0.5, y as f64 + 0.5, w, h));
            covered.push(centre.is_some());
            if n == 1 {
                color.push(centre.unwrap_or(bg));
                continue;
            }
            let mut sum = DVec3::ZERO;
            for sy in 0..n {
                for sx in 0..n {
                    let (fx, fy) = ((sx as f64 + 0.5) / n as f64, (sy as f64 + 0.5) / n as f64);
                    sum += shade_ray(view.ray(x as f64 + fx, y as f64 + fy, w, h)).unwrap_or(bg);
                }
            }
            color.push(sum / (n * n) as f64);
        }
    }
    Some(RefImage {
        width: w,
        height: h,
        color,
        covered,
    })
}
