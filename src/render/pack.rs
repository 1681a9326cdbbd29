//! Vertex packing: what each pipeline's vertex buffer holds, and how a mesh is laid into it.
//!
//! Only what the shading needs is packed ([`VertexFormat`]): position and normal always, the
//! face centroid for face shading that depends on the lit point, texture coordinates when
//! textured.
//!
//! Face (flat) shading never needs three vertices per triangle. Its per-face values ride on
//! each triangle's *provoking vertex* (the one whose outputs a `flat` varying takes), in one
//! of two layouts:
//! - an indexed list ([`Provoking`]): each triangle rotated so that its first corner is its
//!   provoking vertex. Faces that share a corner and light alike share it
//!   ([`FaceGroups`], `render/faces.rs`): on the procedural solids, both triangles of each
//!   quad, so the list has as many vertices as Gouraud's; elsewhere about one per triangle.
//! - triangle strips ([`Strips`]), drawn with primitive restart: the provoking vertex of a
//!   strip's k-th triangle is its k-th vertex, so one vertex per strip position carries the
//!   face values of the triangle it provokes; about one vertex per triangle, each shaded
//!   once, and a third of a list's indices.
//!
//! `FlatLayout::Auto` takes whichever shades fewer vertices. The de-indexed list they replaced
//! (three vertices per triangle) is kept, selectable, to measure against. All give the same
//! image: the same vertex shader computes the same colour from the same face values, and the
//! fragment shader takes it unchanged from the provoking vertex.

use ash::vk;

pub(crate) use super::faces::FaceGroups;
use super::faces::{shaded_vertices, NONE};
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
    /// An indexed list, with a provoking vertex per face group carrying its lead's face values
    /// (`render/faces.rs`: as many vertices as Gouraud's on the procedural solids under distant
    /// lights, about one per triangle where no faces share).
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

/// Flat shading's indexed form of `mesh`: the indices, each triangle rotated so that its first
/// corner is its group's provoking vertex, and for every vertex the source vertex it copies and
/// the triangle whose face values it carries (`u32::MAX` for none). A mesh vertex may appear
/// twice: once as itself, once as a copy for a group no corner was left for
/// ([`FaceGroups::provoking_corners`]). Vertices unused by the list are dropped.
/// Degenerate triangles (no face normal, no area) are dropped, as the de-indexed layout drops
/// them. The triangles keep the mesh's order (its vertex-cache order).
pub(crate) struct Provoking {
    /// Three per kept triangle.
    pub indices: Vec<u32>,
    /// Per output vertex: the mesh vertex whose position (and texture coordinate) it has.
    pub source: Vec<u32>,
    /// Per output vertex: the triangle whose face values it carries, or `u32::MAX`.
    pub owner: Vec<u32>,
}

impl Provoking {
    /// One provoking vertex per group of `groups`: a corner its faces share where the matching
    /// found one, else a copy of such a corner.
    pub fn new(mesh: &Mesh, groups: &FaceGroups) -> Provoking {
        let n = mesh.positions.len();
        let mut owner = vec![NONE; n];
        let mut source: Vec<u32> = (0..n as u32).collect();
        let vertex: Vec<u32> = groups
            .provoking_corners(n)
            .into_iter()
            .enumerate()
            .map(|(g, c)| {
                let lead = groups.lead[g];
                if c != NONE {
                    owner[c as usize] = lead;
                    return c;
                }
                source.push(groups.shared_corner(g));
                owner.push(lead);
                (source.len() - 1) as u32
            })
            .collect();
        let mut indices = Vec::with_capacity(mesh.indices.len());
        for t in 0..mesh.triangle_count() {
            let g = groups.group[t];
            if g == NONE {
                continue;
            }
            let v = vertex[g as usize];
            let tri = mesh.triangle(t).map(|i| i as u32);
            // Rotating a triangle's corners keeps its winding.
            let k = (0..3).find(|&k| tri[k] == source[v as usize]);
            debug_assert!(k.is_some(), "a group's vertex is a corner of each of its faces");
            let k = k.unwrap_or(0);
            indices.extend_from_slice(&[v, tri[(k + 1) % 3], tri[(k + 2) % 3]]);
        }
        // Vertices renumbered in the order the list first uses them, as the mesh's are
        // (`Mesh::number_by_first_use`): rotating the triangles changed that order, and the
        // copies sat at the end. Fetched in order again, flat's frame at 256 stacks went from
        // 1.02× Gouraud's to 0.99× (mean of six interleaved runs, 512²).
        let mut remap = vec![NONE; source.len()];
        let (mut by_use, mut owners) = (Vec::with_capacity(source.len()), Vec::with_capacity(source.len()));
        for i in &mut indices {
            if remap[*i as usize] == NONE {
                remap[*i as usize] = by_use.len() as u32;
                by_use.push(source[*i as usize]);
                owners.push(owner[*i as usize]);
            }
            *i = remap[*i as usize];
        }
        Provoking {
            indices,
            source: by_use,
            owner: owners,
        }
    }
}

/// Strips are chosen only while they need at most this many vertices per triangle (and fewer
/// than the list shades, see [`FlatLayout::for_mesh`]). On lavapipe (`ashade bench --ab`, and
/// four more interleaved runs) strips on the teapot, fandisk, Spot and the bunny (1.10–1.26
/// per triangle) took 0.93–1.06 of the list's frame from run to run, no consistent gain, so
/// those stay lists.
pub const STRIPS_MAX_PER_TRIANGLE: f64 = 1.05;

/// Flat shading's faces of one mesh, for one kind of face value: their groups and the indexed
/// list made from them (made once per mesh, and shared by the layout choice and the packing).
pub(crate) struct FlatFaces {
    /// Whether faces that agree share a provoking vertex (see [`FlatFaces::new`]).
    pub shared: bool,
    /// Which faces share a provoking vertex and whose values they carry.
    pub groups: FaceGroups,
    /// The indexed list.
    pub list: Provoking,
    /// The list's vertex shader invocations in lavapipe's cache ([`shaded_vertices`]).
    pub shaded: usize,
}

impl FlatFaces {
    /// `shared`: whether faces whose normals agree may share one provoking vertex, as they may
    /// when nothing but the normal reaches the colour (no face point); else every face alone.
    pub fn new(mesh: &Mesh, shared: bool) -> FlatFaces {
        let groups = if shared {
            FaceGroups::coplanar(mesh)
        } else {
            FaceGroups::singles(mesh)
        };
        let list = Provoking::new(mesh, &groups);
        let shaded = shaded_vertices(&list.indices);
        FlatFaces {
            shared,
            groups,
            list,
            shaded,
        }
    }

    /// Whether strips could shade fewer vertices than the list: they shade one per triangle
    /// at least, so not where the list shades no more than that (then no strips are walked).
    pub fn strips_may_win(&self) -> bool {
        self.shaded > self.list.indices.len() / 3
    }
}

impl FlatLayout {
    /// What `self` means for `mesh`: `Auto` becomes `Strips` or `Indexed`, the others stay.
    /// `Auto` takes strips where they need at most [`STRIPS_MAX_PER_TRIANGLE`] vertices per
    /// triangle and fewer than the list's shaded vertices ([`shaded_vertices`]), each strip
    /// vertex being shaded once (none are walked where the list shades at most one per
    /// triangle). `strips` is the mesh's walk, made here when `Auto` needs it and none was
    /// given; `faces`, the mesh's list.
    pub(crate) fn for_mesh(self, strips: Option<&Strips>, faces: &FlatFaces, mesh: &Mesh) -> FlatLayout {
        match self {
            FlatLayout::Auto if !faces.strips_may_win() => FlatLayout::Indexed,
            FlatLayout::Auto => {
                let mut made = None;
                let s = strips.unwrap_or_else(|| made.insert(Strips::new(mesh)));
                if s.per_triangle() <= STRIPS_MAX_PER_TRIANGLE && s.source.len() < faces.shaded {
                    FlatLayout::Strips
                } else {
                    FlatLayout::Indexed
                }
            }
            other => other,
        }
    }
}

/// Lays `mesh` out in `format` (see the module docs). `strips` and `faces`: the mesh's walk
/// and flat faces (for `format`'s face point), if already made; else they are made here when
/// needed.
pub(crate) fn vertex_data(
    mesh: &Mesh,
    format: VertexFormat,
    flat: FlatLayout,
    strips: Option<&Strips>,
    faces: Option<&FlatFaces>,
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
    let mut made_faces = None;
    let faces: &FlatFaces = match faces {
        // Faces alone suit every format; shared ones, only a format without a face point.
        Some(f) if !(f.shared && format.face_point) => f,
        _ => made_faces.insert(FlatFaces::new(mesh, !format.face_point)),
    };
    // A face's values: its group lead's normal, and its own centroid.
    let face_values = |t: usize| -> Option<([f32; 3], [f32; 3])> {
        let n = mesh.face_normal(faces.groups.lead_of(t)?)?;
        Some((n.as_vec3().to_array(), mesh.face_centroid(t).as_vec3().to_array()))
    };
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
            match (owner != NONE).then(|| face_values(owner as usize)).flatten() {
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
            let p = &faces.list;
            Ok(provoked(data, &p.source, &p.owner, p.indices.clone()))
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
    fn every_group_provokes_its_own_vertex_with_its_leads_face_values() {
        for m in [uv_sphere(16).unwrap(), cube()] {
            for shared in [false, true] {
                let f = FlatFaces::new(&m, shared);
                let p = &f.list;
                assert_eq!(p.indices.len(), m.indices.len());
                // Per provoking vertex, the group it provokes: never two.
                let mut provokes = std::collections::HashMap::new();
                for (k, tri) in p.indices.chunks_exact(3).enumerate() {
                    let g = f.groups.group[k];
                    assert_eq!(
                        *provokes.entry(tri[0]).or_insert(g),
                        g,
                        "{}: vertex {} provokes two groups",
                        m.name,
                        tri[0]
                    );
                    assert_eq!(p.owner[tri[0] as usize], f.groups.lead[g as usize]);
                    // Same corners, same winding, as the source triangle.
                    let src: Vec<u32> = tri.iter().map(|&v| p.source[v as usize]).collect();
                    let orig = &m.indices[3 * k..3 * k + 3];
                    let r = (0..3).find(|&s| orig[s] == src[0]).expect("first corner is a corner");
                    assert_eq!(src, [orig[r], orig[(r + 1) % 3], orig[(r + 2) % 3]]);
                }
                assert!(p.source.len() <= m.triangle_count() + m.positions.len());
                if shared {
                    // The quads' and the cube faces' two triangles share one: Gouraud's count.
                    assert_eq!(p.source.len(), m.positions.len(), "{}", m.name);
                } else {
                    assert_eq!(f.groups.len(), m.triangle_count());
                }
            }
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
                vertex_data(&m, format, FlatLayout::Indexed, None, None).unwrap(),
                vertex_data(&m, format, FlatLayout::DeIndexed, None, None).unwrap(),
            );
            let floats = format.layout().stride as usize / 4;
            assert_eq!(floats, face_floats.end);
            let ix = a.indices.unwrap();
            let faces = FlatFaces::new(&m, !point);
            let mut led = 0; // faces shaded with another face's normal
            for (k, &v) in ix.iter().enumerate().step_by(3) {
                let provoking = &a.data[v as usize * floats..(v as usize + 1) * floats];
                // The de-indexed triangle k/3: any corner carries the face values.
                let t = k / 3;
                let de = &b.data[3 * t * floats..(3 * t + 1) * floats];
                assert_eq!(provoking[face_floats.clone()], de[face_floats.clone()], "triangle {t}");
                // The face normal of its group's lead: its own where each face is alone.
                let lead = faces.groups.lead_of(t).unwrap();
                led += (lead != t) as usize;
                let n = m.face_normal(lead).unwrap().as_vec3().to_array();
                assert_eq!(provoking[3..6], n, "triangle {t}");
            }
            assert_eq!(b.vertices, 3 * m.triangle_count());
            // A face point keeps every face alone; without one, each quad's second triangle
            // takes its first one's normal (all but the 2·16 pole triangles of 224).
            assert_eq!(led, if point { 0 } else { (m.triangle_count() - 32) / 2 });
        }
    }
}
