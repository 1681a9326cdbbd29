//! Vertex packing: what each pipeline's vertex buffer holds, and how a mesh is laid into it.
//!
//! Only what the shading needs is packed ([`VertexFormat`]): position and normal always, the
//! face centroid for face shading that depends on the lit point, texture coordinates when
//! textured or normal-mapped, a colour when the mesh has vertex colours (on a provoking
//! vertex, its face's), a tangent when normal-mapped, joints and weights when skinned, four
//! morph targets' displacements when morphed.
//!
//! Flat (face) shading carries each triangle's face values on its *provoking vertex*, the first
//! one, whose outputs a `flat` varying takes. meshoptimizer's provoking index buffer
//! ([`Provoking`]) gives every triangle a provoking vertex of its own whose index is the
//! triangle's primitive id, so each face is lit with exactly its own normal, centroid and
//! colour: the image is the one three vertices per triangle would give, from about one vertex
//! per triangle.

use super::program::{NormalFormat, VertexFormat};
use crate::mesh::Mesh;
use crate::{Error, Result};

/// The octahedral code of unit vector `n`, as two SNORM16 values packed low-first in a u32.
pub(crate) fn oct16(n: [f32; 3]) -> u32 {
    let [x, y, z] = n.map(|c| c as f64);
    let l1 = x.abs() + y.abs() + z.abs();
    let (mut u, mut v) = (x / l1, y / l1);
    if z < 0.0 {
        let sign = |c: f64| if c >= 0.0 { 1.0 } else { -1.0 };
        (u, v) = ((1.0 - v.abs()) * sign(u), (1.0 - u.abs()) * sign(v));
    }
    let q = |c: f64| ((c.clamp(-1.0, 1.0) * 32767.0).round() as i16) as u16 as u32;
    q(u) | (q(v) << 16)
}

/// Two vertices per edge of `edges`, in `edge_layout()`; a boundary edge's n1 is zero.
pub(crate) fn edge_data(edges: &[crate::mesh::Edge]) -> Vec<f32> {
    let mut data = Vec::with_capacity(edges.len() * 24);
    for e in edges {
        let mid = ((e.a + e.b) * 0.5).as_vec3().to_array();
        let n0 = e.n0.as_vec3().to_array();
        let n1 = e.n1.unwrap_or(glam::DVec3::ZERO).as_vec3().to_array();
        for p in [e.a, e.b] {
            data.extend_from_slice(&p.as_vec3().to_array());
            data.extend_from_slice(&mid);
            data.extend_from_slice(&n0);
            data.extend_from_slice(&n1);
        }
    }
    data
}

/// A mesh laid out for one pipeline.
pub(crate) struct Packed {
    /// Interleaved vertices in the format's layout.
    pub data: Vec<f32>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
    /// Vertices in `data`.
    pub vertices: usize,
}

/// Flat shading's index list for `mesh`: meshoptimizer's provoking index buffer over its
/// non-degenerate triangles (a degenerate one has no face normal and covers no pixel). Output
/// vertex `t` is the provoking vertex of kept triangle `t`; the rest are plain corners.
pub(crate) struct Provoking {
    /// Three per kept triangle, the first equal to the triangle's position in the list.
    pub indices: Vec<u32>,
    /// Per output vertex: the mesh vertex whose position (and texture coordinate) it has.
    pub source: Vec<u32>,
    /// Per kept triangle: its index in the mesh, whose face values its provoking vertex carries.
    pub faces: Vec<u32>,
}

impl Provoking {
    /// The list of `mesh`, triangles in the mesh's order.
    pub fn new(mesh: &Mesh) -> Provoking {
        let faces: Vec<u32> = (0..mesh.triangle_count())
            .filter(|&t| mesh.face_normal(t).is_some())
            .map(|t| t as u32)
            .collect();
        let kept: Vec<u32> = faces
            .iter()
            .flat_map(|&t| mesh.triangle(t as usize).map(|i| i as u32))
            .collect();
        let (indices, source) = meshopt::generate_provoking_indices(&kept, mesh.positions.len());
        Provoking { indices, source, faces }
    }
}

/// `have`, an attribute of `mesh`, where the format carries it (`on`): the plan chose the
/// format from the mesh, so a format asking for what the mesh lacks is an internal error.
fn carried<'a, T>(on: bool, have: &'a Option<T>, mesh: &Mesh, what: &str) -> Result<Option<&'a T>> {
    match (on, have) {
        (false, _) => Ok(None),
        (true, Some(v)) => Ok(Some(v)),
        (true, None) => Err(Error::Internal(format!(
            "{}: a format with {what} for a mesh without them",
            mesh.name
        ))),
    }
}

/// Lays `mesh` out in `format` (see the module docs).
pub(crate) fn vertex_data(mesh: &Mesh, format: VertexFormat) -> Result<Packed> {
    let uv = if format.texcoords() {
        Some(mesh.texcoords.as_ref().ok_or_else(|| Error::Mesh {
            path: mesh.name.clone().into(),
            line: None,
            message: "textured shading needs texture coordinates and the mesh has none".into(),
        })?)
    } else {
        None
    };
    let tangents = carried(format.tangents, &mesh.tangents, mesh, "tangents")?;
    let colors = carried(format.colors, &mesh.colors, mesh, "colours")?;
    let skin = carried(format.skinned, &mesh.skin, mesh, "skin weights")?;
    let morphs = carried(format.morphed, &mesh.morphs, mesh, "morph targets")?;
    let floats = format.layout().stride as usize / 4;
    let normals = format.normals;
    let mut data = Vec::new();
    // `face`: the face's centroid and colour, on the vertex that provokes it.
    let push = |data: &mut Vec<f32>, i: usize, normal: &[f32; 3], face: Option<(&[f32; 3], [f32; 3])>| {
        data.extend_from_slice(&mesh.positions[i]);
        match normals {
            NormalFormat::F32 => data.extend_from_slice(normal),
            // The two SNORM16 halves in one 4-byte slot, low half first as the host is
            // little-endian (as every Vulkan host ashade builds for).
            NormalFormat::Oct16 => data.push(f32::from_bits(oct16(*normal).to_le())),
        }
        if let (true, Some((c, _))) = (format.face_point, face) {
            data.extend_from_slice(c);
        }
        if let Some(uv) = uv {
            data.extend_from_slice(&uv[i]);
        }
        if let Some(colors) = colors {
            data.extend_from_slice(&face.map_or(colors[i], |f| f.1));
        }
        if let Some(tangents) = tangents {
            data.extend_from_slice(&tangents[i]);
        }
        if let Some(skin) = skin {
            // Four UINT16 joints in two 4-byte slots, low half first (little-endian hosts).
            let j = skin[i].joints.map(u32::from);
            data.extend([j[0] | j[1] << 16, j[2] | j[3] << 16].map(f32::from_bits));
            data.extend_from_slice(&skin[i].weights);
        }
        if let Some(m) = morphs {
            data.extend(m[i].position.iter().chain(&m[i].normal).flatten());
        }
    };
    if !format.face {
        data.reserve(mesh.positions.len() * floats);
        for i in 0..mesh.positions.len() {
            push(&mut data, i, &mesh.normals[i], None);
        }
        return Ok(Packed {
            data,
            indices: mesh.indices.clone(),
            vertices: mesh.positions.len(),
        });
    }
    let list = Provoking::new(mesh);
    data.reserve(list.source.len() * floats);
    for (v, &src) in list.source.iter().enumerate() {
        let src = src as usize;
        let face = list.faces.get(v).and_then(|&t| {
            let n = mesh.face_normal(t as usize)?;
            Some((
                n.as_vec3().to_array(),
                mesh.face_centroid(t as usize).as_vec3().to_array(),
                face_color(mesh, t as usize),
            ))
        });
        match face {
            Some((n, c, rgb)) => push(&mut data, src, &n, Some((&c, rgb))),
            // A vertex that provokes no triangle feeds no flat colour; its own normal keeps
            // the vertex shader's arithmetic finite.
            None => push(
                &mut data,
                src,
                &mesh.normals[src],
                Some((&mesh.positions[src], [1.0; 3])),
            ),
        }
    }
    Ok(Packed {
        data,
        indices: list.indices,
        vertices: list.source.len(),
    })
}

/// The colour face shading lights triangle `t` with: the mean of its corners' (the colour at
/// the centroid, where it is lit), or 1 where the mesh has none.
fn face_color(mesh: &Mesh, t: usize) -> [f32; 3] {
    let Some(c) = &mesh.colors else { return [1.0; 3] };
    let [a, b, d] = mesh.triangle(t);
    std::array::from_fn(|k| ((c[a][k] as f64 + c[b][k] as f64 + c[d][k] as f64) / 3.0) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{cube, uv_sphere};
    use crate::shading::Preset;

    /// The decoder of shaders/mesh.vert, in f64.
    fn oct_decode(code: u32) -> [f64; 3] {
        let c = |h: u32| (h as u16 as i16) as f64 / 32767.0;
        let (x, y) = (c(code & 0xffff), c(code >> 16));
        let z = 1.0 - x.abs() - y.abs();
        let sign = |c: f64| if c >= 0.0 { 1.0 } else { -1.0 };
        let (x, y) = if z < 0.0 {
            ((1.0 - y.abs()) * sign(x), (1.0 - x.abs()) * sign(y))
        } else {
            (x, y)
        };
        let l = (x * x + y * y + z * z).sqrt();
        [x / l, y / l, z / l]
    }

    #[test]
    fn octahedral_normals_come_back_within_their_stated_error() {
        let m = uv_sphere(64).unwrap();
        let mut worst = 0.0f64;
        let mut tests: Vec<[f32; 3]> = m.normals.clone();
        tests.extend([[0., 0., 1.], [0., 0., -1.], [1., 0., 0.], [-1., 0., 0.], [0., -1., 0.]]);
        tests.push([0.577_350_3, -0.577_350_3, -0.577_350_3]);
        for n in tests {
            let d = oct_decode(oct16(n));
            // The angle from the cross product: acos near 1 would turn the f32 normals' length
            // error (~1e-7) into a false 3e-4 rad.
            let n = n.map(|c| c as f64);
            let cross = [
                n[1] * d[2] - n[2] * d[1],
                n[2] * d[0] - n[0] * d[2],
                n[0] * d[1] - n[1] * d[0],
            ];
            let dot: f64 = (0..3).map(|k| d[k] * n[k]).sum();
            let a = cross.iter().map(|c| c * c).sum::<f64>().sqrt().atan2(dot);
            worst = worst.max(a);
        }
        assert!(worst < 7e-5, "worst angle {worst} rad");
    }

    #[test]
    fn every_triangle_provokes_its_own_vertex_with_its_own_face_values() {
        for m in [uv_sphere(16).unwrap(), cube()] {
            for point in [false, true] {
                let format = VertexFormat::new(Preset::Flat.shading(), point, false, NormalFormat::F32);
                let packed = vertex_data(&m, format).unwrap();
                let floats = format.layout().stride as usize / 4;
                let ix = packed.indices;
                let list = Provoking::new(&m);
                assert_eq!(ix.len(), m.indices.len(), "{}", m.name);
                for (t, tri) in ix.chunks_exact(3).enumerate() {
                    assert_eq!(
                        tri[0] as usize, t,
                        "{}: the provoking vertex is the primitive id",
                        m.name
                    );
                    // Same corners, same winding, as the source triangle.
                    let src: Vec<u32> = tri.iter().map(|&v| list.source[v as usize]).collect();
                    let orig = &m.indices[3 * t..3 * t + 3];
                    let r = (0..3).find(|&s| orig[s] == src[0]).expect("first corner is a corner");
                    assert_eq!(src, [orig[r], orig[(r + 1) % 3], orig[(r + 2) % 3]]);
                    let v = &packed.data[t * floats..(t + 1) * floats];
                    assert_eq!(v[3..6], m.face_normal(t).unwrap().as_vec3().to_array());
                    if point {
                        assert_eq!(v[6..9], m.face_centroid(t).as_vec3().to_array());
                    }
                }
            }
        }
    }
}
