//! Vertex packing: what each pipeline's vertex buffer holds, and how a mesh is laid into it.
//!
//! Only what the shading needs is packed ([`VertexFormat`]): position and normal always, the
//! face centroid for face shading that depends on the lit point, texture coordinates when
//! textured.
//!
//! Face (flat) shading never needs a triangle list. Its per-face values ride on each
//! triangle's *provoking vertex* (the one whose outputs a `flat` varying takes), and in a
//! triangle strip the provoking vertex of the strip's k-th triangle is its k-th vertex: every
//! position in a strip but the last two provokes exactly one triangle. So [`Strips`] walks the
//! mesh into strips and lays one vertex per strip position, carrying the face values of the
//! triangle it provokes; the strips are drawn with primitive restart between them. On a
//! regular mesh that is about one vertex per triangle, each fetched and shaded once, and a
//! quarter of the index traffic of a list. Two layouts are kept, selectable, to measure
//! against: an indexed list with a provoking vertex of its own per triangle
//! ([`Provoking`], about one vertex per triangle too, but three indices each), and the
//! de-indexed list it replaced (three vertices per triangle). All three give the same image:
//! the same vertex shader computes the same colour from the same face values, and the
//! fragment shader takes it unchanged from the provoking vertex.

use ash::vk;

use super::program::VertexFormat;
pub(crate) use super::strips::Strips;
use crate::mesh::Mesh;
use crate::vk::VertexLayout;
use crate::{Error, Result};

/// How flat (face) shading lays out its per-face values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FlatLayout {
    /// Per mesh: strips where they need at most [`STRIPS_MAX_PER_TRIANGLE`] vertices per
    /// triangle, else the indexed list.
    #[default]
    Auto,
    /// Triangle strips with primitive restart, one vertex per strip position carrying the face
    /// values of the triangle it provokes (chained as `render/strips.rs` describes).
    Strips,
    /// An indexed list, with a provoking vertex per triangle carrying its face values (about
    /// one vertex per triangle on a closed mesh).
    Indexed,
    /// Three vertices per triangle, each carrying the face values (the former layout).
    DeIndexed,
}

/// How vertex normals are stored: a measured trade of bytes per vertex against accuracy
/// (`ashade bench --ab` times both and measures their error against the exact sphere).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NormalFormat {
    /// Three 32-bit floats (12 bytes).
    #[default]
    F32,
    /// Octahedral encoding in two 16-bit SNORM components (4 bytes); the decoded direction is
    /// within 7e-5 rad of the original (6.4e-5 is the worst seen over random directions).
    Oct16,
}

impl std::str::FromStr for NormalFormat {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<NormalFormat, String> {
        match s {
            "f32" => Ok(NormalFormat::F32),
            "oct16" => Ok(NormalFormat::Oct16),
            _ => Err(format!("unknown normal format {s:?}; expected f32 or oct16")),
        }
    }
}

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

/// The layout of the silhouette edge lines: position, edge midpoint, two face normals.
pub(crate) fn edge_layout() -> VertexLayout {
    let f3 = vk::Format::R32G32B32_SFLOAT;
    VertexLayout {
        stride: 48,
        attributes: vec![(0, f3, 0), (1, f3, 12), (2, f3, 24), (3, f3, 36)],
    }
}

/// Two vertices per edge of `mesh`, in `edge_layout()`; a boundary edge's n1 is zero.
pub(crate) fn edge_data(mesh: &Mesh) -> Vec<f32> {
    let edges = crate::mesh::edges(mesh);
    let mut data = Vec::with_capacity(edges.len() * 24);
    for e in &edges {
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
    /// Three indices per triangle; `None` for a de-indexed mesh (draw `vertices` in order).
    pub indices: Option<Vec<u32>>,
    /// Vertices in `data`.
    pub vertices: usize,
}

/// Flat shading's indexed form of `mesh`: the indices, each triangle rotated so its first
/// corner is its own provoking vertex, and for every vertex the source vertex it copies and
/// the triangle it provokes (`u32::MAX` for none). Vertices past the mesh's are duplicates.
/// Degenerate triangles (no face normal, no area) are dropped, as the de-indexed layout
/// drops them.
pub(crate) struct Provoking {
    /// Three per kept triangle.
    pub indices: Vec<u32>,
    /// Per output vertex: the mesh vertex whose position (and texture coordinate) it has.
    pub source: Vec<u32>,
    /// Per output vertex: the triangle whose face values it carries, or `u32::MAX`.
    pub owner: Vec<u32>,
}

impl Provoking {
    /// Assigns provoking vertices greedily in triangle order: the first corner not yet taken,
    /// else a duplicate of the first corner.
    pub fn new(mesh: &Mesh) -> Provoking {
        const NONE: u32 = u32::MAX;
        let n = mesh.positions.len();
        let mut owner = vec![NONE; n];
        let mut source: Vec<u32> = (0..n as u32).collect();
        let mut indices = Vec::with_capacity(mesh.indices.len());
        for t in 0..mesh.triangle_count() {
            if mesh.face_normal(t).is_none() {
                continue;
            }
            let tri = mesh.triangle(t).map(|i| i as u32);
            // Rotating a triangle's corners keeps its winding.
            let rotated = match (0..3).find(|&k| owner[tri[k] as usize] == NONE) {
                Some(k) => {
                    owner[tri[k] as usize] = t as u32;
                    [tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]]
                }
                None => {
                    source.push(tri[0]);
                    owner.push(t as u32);
                    [(source.len() - 1) as u32, tri[1], tri[2]]
                }
            };
            indices.extend_from_slice(&rotated);
        }
        Provoking { indices, source, owner }
    }
}

/// Strips are chosen while they need at most this many vertices per triangle. Every vertex of
/// a strip is fetched and shaded once; a vertex-cache-ordered list shades about one per
/// triangle too, with three indices each. On lavapipe (`ashade bench --ab`, and four more
/// interleaved runs) strips took 0.85–0.97 of the list's frame on the sphere and torus
/// (1.00–1.02 per triangle); on the teapot, fandisk, Spot and the bunny (1.10–1.26) they took
/// 0.93–1.06 of it from run to run, no consistent gain, so those stay lists.
pub const STRIPS_MAX_PER_TRIANGLE: f64 = 1.05;

impl FlatLayout {
    /// What `self` means for `mesh`: `Auto` becomes `Strips` or `Indexed`, the others stay.
    /// `strips` is the mesh's walk, made here when `Auto` needs it and none was given.
    pub(crate) fn for_mesh(self, strips: Option<&Strips>, mesh: &Mesh) -> FlatLayout {
        match self {
            FlatLayout::Auto => {
                let mut made = None;
                let s = strips.unwrap_or_else(|| made.insert(Strips::new(mesh)));
                if s.per_triangle() <= STRIPS_MAX_PER_TRIANGLE {
                    FlatLayout::Strips
                } else {
                    FlatLayout::Indexed
                }
            }
            other => other,
        }
    }
}

/// Lays `mesh` out in `format` (see the module docs).
/// `strips`: the mesh's walk, if already made (else it is made here when needed).
pub(crate) fn vertex_data(
    mesh: &Mesh,
    format: VertexFormat,
    flat: FlatLayout,
    strips: Option<&Strips>,
) -> Result<Packed> {
    let uv = if format.textured {
        Some(mesh.texcoords.as_ref().ok_or_else(|| Error::Mesh {
            path: mesh.name.clone().into(),
            line: None,
            message: "textured shading needs texture coordinates and the mesh has none".into(),
        })?)
    } else {
        None
    };
    let floats = format.layout().stride as usize / 4;
    let normals = format.normals;
    let face_values = |t: usize| -> Option<([f32; 3], [f32; 3])> {
        let n = mesh.face_normal(t)?;
        Some((n.as_vec3().to_array(), mesh.face_centroid(t).as_vec3().to_array()))
    };
    let mut data = Vec::new();
    let push = |data: &mut Vec<f32>, i: usize, normal: &[f32; 3], face: Option<&[f32; 3]>| {
        data.extend_from_slice(&mesh.positions[i]);
        match normals {
            NormalFormat::F32 => data.extend_from_slice(normal),
            // The two SNORM16 halves in one 4-byte slot, low half first as the host is
            // little-endian (as every Vulkan host ashade builds for).
            NormalFormat::Oct16 => data.push(f32::from_bits(oct16(*normal).to_le())),
        }
        if let (true, Some(c)) = (format.face_point, face) {
            data.extend_from_slice(c);
        }
        if let Some(uv) = uv {
            data.extend_from_slice(&uv[i]);
        }
    };
    if !format.face {
        data.reserve(mesh.positions.len() * floats);
        for i in 0..mesh.positions.len() {
            push(&mut data, i, &mesh.normals[i], None);
        }
        return Ok(Packed {
            data,
            indices: Some(mesh.indices.clone()),
            vertices: mesh.positions.len(),
        });
    }
    let layout = if format.strips {
        FlatLayout::Strips
    } else {
        match flat {
            FlatLayout::DeIndexed => FlatLayout::DeIndexed,
            _ => FlatLayout::Indexed,
        }
    };
    // One vertex per entry of `source`, carrying the face values of the triangle `owner` names.
    // A vertex that provokes no triangle (a strip's last two) feeds no flat colour; its own
    // normal keeps the vertex shader's arithmetic finite.
    let provoked = |mut data: Vec<f32>, source: &[u32], owner: &[u32], indices: Vec<u32>| {
        data.reserve(source.len() * floats);
        for (&src, &owner) in source.iter().zip(owner) {
            let src = src as usize;
            match (owner != u32::MAX).then(|| face_values(owner as usize)).flatten() {
                Some((n, c)) => push(&mut data, src, &n, Some(&c)),
                None => push(&mut data, src, &mesh.normals[src], Some(&mesh.positions[src])),
            }
        }
        Packed {
            data,
            indices: Some(indices),
            vertices: source.len(),
        }
    };
    match layout {
        FlatLayout::DeIndexed => {
            data.reserve(mesh.indices.len() * floats);
            for t in 0..mesh.triangle_count() {
                let Some((n, c)) = face_values(t) else { continue };
                for i in mesh.triangle(t) {
                    push(&mut data, i, &n, Some(&c));
                }
            }
            let vertices = data.len() / floats;
            Ok(Packed {
                data,
                indices: None,
                vertices,
            })
        }
        FlatLayout::Auto | FlatLayout::Strips => {
            let mut made = None;
            let p = strips.unwrap_or_else(|| made.insert(Strips::new(mesh)));
            Ok(provoked(data, &p.source, &p.owner, p.indices.clone()))
        }
        FlatLayout::Indexed => {
            let p = Provoking::new(mesh);
            Ok(provoked(data, &p.source, &p.owner, p.indices))
        }
    }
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
    fn every_triangle_provokes_its_own_vertex_with_its_face_values() {
        for m in [uv_sphere(16).unwrap(), cube()] {
            let p = Provoking::new(&m);
            assert_eq!(p.indices.len(), m.indices.len());
            let mut seen = std::collections::HashSet::new();
            for (k, tri) in p.indices.chunks_exact(3).enumerate() {
                assert!(seen.insert(tri[0]), "{}: vertex {} provokes twice", m.name, tri[0]);
                assert_eq!(p.owner[tri[0] as usize], k as u32);
                // Same corners, same winding, as the source triangle.
                let src: Vec<u32> = tri.iter().map(|&v| p.source[v as usize]).collect();
                let orig = &m.indices[3 * k..3 * k + 3];
                let r = (0..3).find(|&s| orig[s] == src[0]).expect("first corner is a corner");
                assert_eq!(src, [orig[r], orig[(r + 1) % 3], orig[(r + 2) % 3]]);
            }
            // About one vertex per triangle on a closed mesh; never more than a de-indexed one.
            assert!(p.source.len() <= m.triangle_count() + m.positions.len());
            assert!(p.source.len() < 3 * m.triangle_count());
        }
    }

    #[test]
    fn indexed_flat_packs_the_same_face_values_as_de_indexed() {
        let m = uv_sphere(8).unwrap();
        let s = Preset::Flat.shading();
        // With a point light the provoking vertex carries the face normal and centroid
        // (floats 3..9); under distant lights only the normal (floats 3..6).
        for (point, face_floats) in [(true, 3..9), (false, 3..6)] {
            let format = VertexFormat::new(s, point, NormalFormat::F32, FlatLayout::Indexed);
            assert_eq!(format.face_point, point);
            let (a, b) = (
                vertex_data(&m, format, FlatLayout::Indexed, None).unwrap(),
                vertex_data(&m, format, FlatLayout::DeIndexed, None).unwrap(),
            );
            let floats = format.layout().stride as usize / 4;
            assert_eq!(floats, face_floats.end);
            let ix = a.indices.unwrap();
            for (k, &v) in ix.iter().enumerate().step_by(3) {
                let provoking = &a.data[v as usize * floats..(v as usize + 1) * floats];
                // The de-indexed triangle k/3: any corner carries the face values.
                let t = k / 3;
                let de = &b.data[3 * t * floats..(3 * t + 1) * floats];
                assert_eq!(provoking[face_floats.clone()], de[face_floats.clone()], "triangle {t}");
                let n = m.face_normal(t).unwrap().as_vec3().to_array();
                assert_eq!(provoking[3..6], n, "triangle {t}");
            }
            assert_eq!(b.vertices, 3 * m.triangle_count());
        }
    }
}
