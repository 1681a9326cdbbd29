//! Procedural meshes: UV sphere, torus, cube, plane.
//!
//! All carry texture coordinates. The sphere's normals are the exact surface normals of the
//! unit sphere at each vertex (its vertices lie on the surface, so these are what the averaged
//! face normals converge to, without the seam and pole artefacts averaging would add).

use std::f64::consts::PI;

use super::{Closure, KnownClosure, Mesh};
use crate::{Error, Result};

/// Largest accepted sphere tessellation: 16384 stacks is 2^30 triangles, past any device.
pub const MAX_STACKS: u32 = 8192;

/// A unit UV sphere at the origin with `stacks` rings of latitude and `2·stacks` slices of
/// longitude: `4·stacks·(stacks − 1)` triangles (single triangles at the poles, no
/// zero-area ones). Counter-clockwise seen from outside.
pub fn uv_sphere(stacks: u32) -> Result<Mesh> {
    if !(2..=MAX_STACKS).contains(&stacks) {
        return Err(Error::limit(
            "tessellation (sphere stacks)",
            stacks,
            format!("2..={MAX_STACKS}"),
        ));
    }
    let slices = 2 * stacks;
    let row = slices + 1; // the seam column is duplicated for texture coordinates
    let mut positions = Vec::with_capacity(((stacks + 1) * row) as usize);
    let mut texcoords = Vec::with_capacity(positions.capacity());
    // Positions are computed from (i, j mod slices), with the poles exact, so the seam column
    // and the pole rows repeat their positions bit for bit: welding by position (silhouette
    // adjacency) then sees a closed surface, not a seam or a fan of boundary edges.
    // The angles' sines and cosines once per stack and per slice (the same f64 values a
    // per-vertex evaluation gives, so the positions are bit for bit the same).
    let theta: Vec<(f64, f64)> = (0..=stacks)
        .map(|i| (PI * i as f64 / stacks as f64).sin_cos())
        .collect();
    let phi: Vec<(f64, f64)> = (0..slices)
        .map(|j| (2.0 * PI * j as f64 / slices as f64).sin_cos())
        .collect();
    let point = |i: u32, j: u32| -> [f32; 3] {
        if i == 0 || i == stacks {
            return [0.0, if i == 0 { 1.0 } else { -1.0 }, 0.0];
        }
        let (st, ct) = theta[i as usize];
        let (sp, cp) = phi[(j % slices) as usize];
        [(st * sp) as f32, ct as f32, (st * cp) as f32]
    };
    for i in 0..=stacks {
        for j in 0..=slices {
            positions.push(point(i, j));
            texcoords.push([j as f32 / slices as f32, i as f32 / stacks as f32]);
        }
    }
    let normals = positions
        .iter()
        .map(|p: &[f32; 3]| {
            let l = p.iter().map(|c| (*c as f64).powi(2)).sum::<f64>().sqrt();
            p.map(|c| (c as f64 / l) as f32)
        })
        .collect();
    let mut indices = Vec::with_capacity((6 * stacks * slices) as usize);
    tiled(stacks, slices, |i, j| {
        let a = i * row + j; // (i, j)
        let b = a + row; // (i+1, j)
        let c = b + 1; // (i+1, j+1)
        let d = a + 1; // (i, j+1)
        if i != 0 {
            indices.extend_from_slice(&[a, b, d]);
        }
        if i != stacks - 1 {
            indices.extend_from_slice(&[d, b, c]);
        }
    });
    Ok(claim_numbered(
        Mesh {
            name: format!("sphere({stacks} stacks)"),
            positions,
            normals,
            texcoords: Some(texcoords),
            colors: None,
            tangents: None,
            skin: None,
            morphs: None,
            indices,
            known_closure: None,
        },
        Closure::Closed { outward: true },
    ))
}

/// Major radius of the procedural torus (centre of the tube to the axis).
pub const TORUS_MAJOR: f64 = 1.0;
/// Minor radius of the procedural torus (the tube).
pub const TORUS_MINOR: f64 = 0.4;

/// A torus around the Y axis, major radius [`TORUS_MAJOR`], minor [`TORUS_MINOR`], with
/// `2·segments` steps around the axis and `segments` around the tube: `4·segments²`
/// triangles. Exact normals; u runs around the axis, v around the tube.
pub fn torus(segments: u32) -> Result<Mesh> {
    if !(3..=MAX_STACKS).contains(&segments) {
        return Err(Error::limit(
            "tessellation (torus segments)",
            segments,
            format!("3..={MAX_STACKS}"),
        ));
    }
    let (around, tube) = (2 * segments, segments);
    let mut m = Mesh {
        name: format!("torus({segments} segments)"),
        texcoords: Some(Vec::new()),
        colors: None,
        tangents: None,
        skin: None,
        morphs: None,
        ..Mesh::default()
    };
    for i in 0..=around {
        // As for the sphere, the seam repeats its positions exactly.
        let phi = 2.0 * PI * (i % around) as f64 / around as f64;
        for j in 0..=tube {
            let theta = 2.0 * PI * (j % tube) as f64 / tube as f64;
            let (sp, cp) = phi.sin_cos();
            let (st, ct) = theta.sin_cos();
            let ring = TORUS_MAJOR + TORUS_MINOR * ct;
            m.positions
                .push([(ring * sp) as f32, (TORUS_MINOR * st) as f32, (ring * cp) as f32]);
            m.normals.push([(ct * sp) as f32, st as f32, (ct * cp) as f32]);
            if let Some(t) = m.texcoords.as_mut() {
                t.push([i as f32 / around as f32, j as f32 / tube as f32]);
            }
        }
    }
    let row = tube + 1;
    let mut indices = Vec::with_capacity((6 * around * tube) as usize);
    tiled(around, tube, |i, j| {
        let a = i * row + j;
        let b = a + row;
        indices.extend_from_slice(&[a, b, a + 1, a + 1, b, b + 1]);
    });
    m.indices = indices;
    Ok(claim_numbered(m, Closure::Closed { outward: true }))
}

/// A cube of side 2 centred at the origin: 24 vertices (4 per face, with that face's normal),
/// 12 triangles.
pub fn cube() -> Mesh {
    // (normal, u axis, v axis) per face; corners are n ± u ± v.
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1., 0., 0.], [0., 0., -1.], [0., 1., 0.]),
        ([-1., 0., 0.], [0., 0., 1.], [0., 1., 0.]),
        ([0., 1., 0.], [1., 0., 0.], [0., 0., -1.]),
        ([0., -1., 0.], [1., 0., 0.], [0., 0., 1.]),
        ([0., 0., 1.], [1., 0., 0.], [0., 1., 0.]),
        ([0., 0., -1.], [-1., 0., 0.], [0., 1., 0.]),
    ];
    let mut m = Mesh {
        name: "cube".into(),
        texcoords: Some(Vec::new()),
        colors: None,
        tangents: None,
        skin: None,
        morphs: None,
        ..Mesh::default()
    };
    for (f, (n, u, v)) in faces.iter().enumerate() {
        let base = (4 * f) as u32;
        for (su, sv) in [(-1., -1.), (1., -1.), (1., 1.), (-1., 1.)] {
            m.positions.push(std::array::from_fn(|k| n[k] + su * u[k] + sv * v[k]));
            m.normals.push(*n);
            if let Some(t) = m.texcoords.as_mut() {
                t.push([(su + 1.) / 2., (1. - sv) / 2.]);
            }
        }
        m.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    claim(m, Closure::Closed { outward: true })
}

/// The side, in quads, of the square tiles a grid's quads are emitted in.
const TILE: u32 = 8;

/// Calls `quad(i, j)` for every cell of a `rows` × `cols` grid of quads, in square tiles of
/// [`TILE`] (row by row within a tile, tiles row by row), not row by row across the grid.
///
/// Why: a GPU shades an indexed vertex once only while it is still in its post-transform
/// cache, which holds far fewer vertices than a long row has. A tile of 8 × 8 quads has 81
/// vertices, reused while they are cached. The triangles, their corners and winding are the
/// same; only their order changes, and no image.
fn tiled(rows: u32, cols: u32, mut quad: impl FnMut(u32, u32)) {
    for ti in (0..rows).step_by(TILE as usize) {
        for tj in (0..cols).step_by(TILE as usize) {
            for i in ti..(ti + TILE).min(rows) {
                for j in tj..(tj + TILE).min(cols) {
                    quad(i, j);
                }
            }
        }
    }
}

/// `mesh` numbered by first use ([`Mesh::number_by_first_use`]), with the closure its
/// construction guarantees recorded.
fn claim_numbered(mut mesh: Mesh, closure: Closure) -> Mesh {
    mesh.number_by_first_use();
    claim(mesh, closure)
}

/// `mesh` with the closure its construction guarantees recorded.
fn claim(mut mesh: Mesh, closure: Closure) -> Mesh {
    mesh.known_closure = Some(KnownClosure::claim(&mesh, closure));
    mesh
}

/// A square of side 2 in the XZ plane at y = 0, facing +Y: 4 vertices, 2 triangles.
pub fn plane() -> Mesh {
    Mesh {
        name: "plane".into(),
        positions: vec![[-1., 0., 1.], [1., 0., 1.], [1., 0., -1.], [-1., 0., -1.]],
        normals: vec![[0., 1., 0.]; 4],
        texcoords: Some(vec![[0., 1.], [1., 1.], [1., 0.], [0., 0.]]),
        colors: None,
        tangents: None,
        skin: None,
        morphs: None,
        indices: vec![0, 1, 2, 0, 2, 3],
        known_closure: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_positions_are_the_per_vertex_formula_bit_for_bit() {
        for stacks in [2, 7, 64] {
            let m = uv_sphere(stacks).unwrap();
            let slices = 2 * stacks;
            // Vertices are numbered by first use; the texture coordinate (j/slices, i/stacks)
            // says which grid point each one is.
            let uv = m.texcoords.as_ref().unwrap();
            // Each pole row has one copy no triangle uses, dropped.
            assert_eq!(m.positions.len() as u32, (stacks + 1) * (slices + 1) - 2);
            for (k, p) in m.positions.iter().enumerate() {
                let [u, v] = uv[k];
                let (i, j) = ((v * stacks as f32).round() as u32, (u * slices as f32).round() as u32);
                if i == 0 || i == stacks {
                    continue;
                }
                let theta = PI * i as f64 / stacks as f64;
                let phi = 2.0 * PI * (j % slices) as f64 / slices as f64;
                let (st, ct) = theta.sin_cos();
                let (sp, cp) = phi.sin_cos();
                let want = [(st * sp) as f32, ct as f32, (st * cp) as f32];
                assert_eq!(
                    p.map(f32::to_bits),
                    want.map(f32::to_bits),
                    "stacks {stacks}, vertex {k}"
                );
            }
        }
    }

    #[test]
    fn sphere_counts_and_outward_winding() {
        let m = uv_sphere(8).unwrap();
        m.validate().unwrap();
        assert_eq!(m.triangle_count(), 4 * 8 * 7);
        for t in 0..m.triangle_count() {
            let n = m.face_normal(t).expect("no degenerate triangle");
            assert!(n.dot(m.face_centroid(t)) > 0.0, "triangle {t} faces inward");
        }
    }

    #[test]
    fn cube_and_plane_wind_toward_their_normals() {
        for m in [cube(), plane()] {
            m.validate().unwrap();
            for t in 0..m.triangle_count() {
                let n = m.face_normal(t).unwrap();
                let v = m.normals[m.triangle(t)[0]];
                assert!(n.dot(glam::DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)) > 0.999);
            }
        }
    }

    #[test]
    fn sphere_is_closed_for_silhouettes() {
        let m = uv_sphere(8).unwrap();
        assert!(
            crate::mesh::edges(&m).iter().all(|e| e.n1.is_some()),
            "seam or pole left open"
        );
    }

    #[test]
    fn torus_is_closed_and_faces_out() {
        let m = torus(6).unwrap();
        m.validate().unwrap();
        assert_eq!(m.triangle_count(), 4 * 36);
        assert!(crate::mesh::edges(&m).iter().all(|e| e.n1.is_some()));
        for t in 0..m.triangle_count() {
            let v = m.normals[m.triangle(t)[0]];
            let n = glam::DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
            assert!(m.face_normal(t).unwrap().dot(n) > 0.5, "triangle {t} faces inward");
        }
    }

    #[test]
    fn sphere_rejects_silly_tessellation() {
        assert!(uv_sphere(1).is_err());
        assert!(uv_sphere(MAX_STACKS + 1).is_err());
    }
}
