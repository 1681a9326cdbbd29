//! The render plan: from a scene, exactly what the GPU must be given — pipelines (mode × light
//! count × pass), the vertex layout each needs, buffers and their sizes, textures, descriptor
//! sets, attachments — derived from the rules [`crate::Renderer::prepare`] itself follows (the
//! vertex format, uniform stride and colour format of `program`, the cull choice of `cull`),
//! so `ashade render --explain` says what a render will build and a test checks the two agree.
//!
//! What a scene does not use is not built: texture coordinates only for textured objects,
//! per-face data (the face normal and centroid, on one provoking vertex per triangle) only
//! for face shading, edge adjacency only with silhouettes, a texture binding only in textured
//! pipelines, one pipeline per distinct mode and cull mode, a mesh shared by objects in one
//! layout uploaded once — and no back face of a closed mesh seen from outside.

use std::collections::HashSet;
use std::fmt;
use std::sync::Arc;

use super::pack::Provoking;
use super::program::{bytes_per_pixel, output_format, uniform_stride, VertexFormat};
use super::{choose_cull, edge_layout, Cull, CullChoice, NormalFormat, SceneAnalysis};
use crate::shading::{name_of, Shading};
use crate::Scene;

/// One pipeline the scene needs.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedPipeline {
    /// What it draws, e.g. `flat (face × lambert), 1 light` or `silhouettes`.
    pub name: String,
    /// The vertex attributes, in order.
    pub attributes: Vec<&'static str>,
    /// Bytes per vertex.
    pub bytes_per_vertex: u32,
    /// Whether it binds a texture.
    pub textured: bool,
}

/// One GPU buffer or image the scene needs.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedResource {
    /// What it holds.
    pub what: String,
    /// Its size in bytes.
    pub bytes: u64,
}

/// Everything a scene needs on the GPU.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Pipelines, in the order they are first used.
    pub pipelines: Vec<PlannedPipeline>,
    /// Vertex, index and edge buffers, textures and the uniform buffer: what `prepare`
    /// uploads (their sum is [`crate::Prepared::uploaded_bytes`]).
    pub uploads: Vec<PlannedResource>,
    /// Attachments and readback buffers, allocated once per output size (a second set when a
    /// sequence keeps two frames in flight).
    pub targets: Vec<PlannedResource>,
    /// Descriptor sets.
    pub descriptor_sets: usize,
    /// Per object: its name and what its draw culls, and why.
    pub culling: Vec<(String, CullChoice)>,
}

impl Plan {
    /// Bytes uploaded to prepare the scene.
    pub fn upload_bytes(&self) -> u64 {
        self.uploads.iter().map(|r| r.bytes).sum()
    }

    /// Everything, uploads and targets.
    pub fn total_bytes(&self) -> u64 {
        self.upload_bytes() + self.targets.iter().map(|r| r.bytes).sum::<u64>()
    }

    /// Adds what the output passes of `options` create at `size` and `samples` per pixel
    /// (nothing for colour alone): their attachments, in the same render pass, and readback
    /// buffers.
    pub fn add_passes(&mut self, size: (u32, u32), samples: u32, options: crate::DrawOptions) {
        let pixels = size.0 as u64 * size.1 as u64;
        let ms = samples > 1;
        let mut add = |what: String, bytes: u64| {
            self.targets.push(PlannedResource {
                what,
                bytes: pixels * bytes,
            })
        };
        let mut passes = vec![];
        match (options.depth, ms) {
            (true, false) => add("depth readback buffer (the depth pass)".into(), 4),
            (true, true) => passes.push(("depth-bits", "R32_UINT", 4)),
            _ => {}
        }
        if options.normal {
            passes.push(("normal", "R32G32B32A32_SFLOAT", 16));
        }
        if options.id {
            passes.push(("id", "R32_UINT", 4));
        }
        for (name, format, bytes) in passes {
            add(
                format!("{name} attachment {format} ({samples} sample)"),
                bytes * samples as u64,
            );
            if ms {
                add(format!("{name} resolve attachment"), bytes);
            }
            add(format!("{name} readback buffer"), bytes);
        }
    }
}

/// The plan for `scene`, with uniform blocks aligned to `uniform_alignment` bytes (the
/// device's `minUniformBufferOffsetAlignment`), on a device that copies frames to a readback
/// buffer.
pub fn plan(scene: &Scene, uniform_alignment: u64) -> Plan {
    plan_on(scene, uniform_alignment, false)
}

/// [`plan`] on a device that reads single-sample frames in place when `reads_in_place` (see
/// [`crate::Readback`]): then there is no readback buffer.
pub fn plan_on(scene: &Scene, uniform_alignment: u64, reads_in_place: bool) -> Plan {
    let mut pipelines: Vec<PlannedPipeline> = Vec::new();
    let mut uploads = Vec::new();
    let mut seen_mesh: HashSet<(*const crate::mesh::Mesh, Option<VertexFormat>)> = HashSet::new();
    let mut seen_texture: HashSet<*const crate::scene::Texture> = HashSet::new();
    let mut sets = 0;
    for object in &scene.objects {
        let s = object.shading;
        let format = VertexFormat::new(
            s,
            scene.has_point_light(),
            object.mesh.colors.is_some(),
            NormalFormat::default(),
        );
        let name = pipeline_name(s, format.colors, scene.lights.len());
        if !pipelines.iter().any(|p| p.name == name) {
            pipelines.push(PlannedPipeline {
                name,
                attributes: format.attribute_names(),
                bytes_per_vertex: format.layout().stride,
                textured: s.textured,
            });
        }
        sets += 1 + s.textured as usize;
        if seen_mesh.insert((Arc::as_ptr(&object.mesh), Some(format))) {
            uploads.extend(mesh_uploads(&object.mesh, format));
        }
        if let (true, Some(t)) = (s.textured, &object.material.texture) {
            if seen_texture.insert(Arc::as_ptr(t)) {
                uploads.push(PlannedResource {
                    what: format!("texture {} ({}x{} RGBA8)", t.name, t.width, t.height),
                    bytes: t.width as u64 * t.height as u64 * 4,
                });
            }
        }
    }
    for object in scene.objects.iter().filter(|o| o.silhouettes.is_some()) {
        let layout = edge_layout();
        if !pipelines.iter().any(|p| p.name == "silhouette edges") {
            pipelines.push(PlannedPipeline {
                name: "silhouette edges".into(),
                attributes: vec!["position", "edge midpoint", "face normal 0", "face normal 1"],
                bytes_per_vertex: layout.stride,
                textured: false,
            });
        }
        if seen_mesh.insert((Arc::as_ptr(&object.mesh), None)) {
            let edges = crate::mesh::edges(&object.mesh).len() as u64;
            if edges > 0 {
                uploads.push(PlannedResource {
                    what: format!("{}: {edges} edges × 2 vertices × {} B", object.mesh.name, layout.stride),
                    bytes: edges * 2 * layout.stride as u64,
                });
            }
        }
    }
    let stride = uniform_stride(uniform_alignment);
    let slots = super::FRAMES_IN_FLIGHT as u64;
    uploads.push(PlannedResource {
        what: format!(
            "uniforms: {} objects × {stride} B × {slots} frames in flight",
            scene.objects.len()
        ),
        bytes: stride * scene.objects.len() as u64 * slots,
    });
    Plan {
        pipelines,
        uploads,
        targets: targets(scene, reads_in_place),
        descriptor_sets: sets,
        culling: culling(scene),
    }
}

/// A mesh pipeline's name in the plan, e.g. `face × lambert, 1 light`.
fn pipeline_name(s: Shading, colors: bool, lights: usize) -> String {
    format!(
        "{} × {}{}{}, {lights} light{}",
        name_of(&s.interpolation),
        name_of(&s.model),
        if s.textured { " × texture" } else { "" },
        if colors { " × vertex colour" } else { "" },
        if lights == 1 { "" } else { "s" }
    )
}

/// The vertex and index buffers of `mesh` in `format`, as `prepare` packs them.
fn mesh_uploads(mesh: &crate::mesh::Mesh, format: VertexFormat) -> [PlannedResource; 2] {
    let stride = format.layout().stride as u64;
    let (vertices, indices, per_triangle) = if format.face {
        let p = Provoking::new(mesh);
        let triangles = p.indices.len() as u64 / 3;
        let note = format!(
            " ({:.2} per triangle, each triangle's first its own provoking vertex)",
            p.source.len() as f64 / triangles.max(1) as f64
        );
        (p.source.len() as u64, p.indices.len() as u64, note)
    } else {
        (mesh.positions.len() as u64, mesh.indices.len() as u64, String::new())
    };
    [
        PlannedResource {
            what: format!("{}: {vertices} vertices × {stride} B{per_triangle}", mesh.name),
            bytes: vertices * stride,
        },
        PlannedResource {
            what: format!("{}: {indices} indices × 4 B", mesh.name),
            bytes: indices * 4,
        },
    ]
}

/// Per object, what its draw culls and why, from the same analysis `prepare` uses.
fn culling(scene: &Scene) -> Vec<(String, CullChoice)> {
    let aspect = scene.aspect();
    let analysis = SceneAnalysis::of(scene);
    scene
        .objects
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let f = analysis.facts(k, o);
            (
                format!("object {} ({})", k + 1, o.mesh.name),
                choose_cull(o, f.as_ref(), &scene.camera, aspect),
            )
        })
        .collect()
}

/// The attachments (and readback buffer) of one output size and format.
fn targets(scene: &Scene, reads_in_place: bool) -> Vec<PlannedResource> {
    let (w, h) = scene.size;
    let pixels = w as u64 * h as u64;
    let samples = scene.samples.max(1) as u64;
    let bpp = bytes_per_pixel(output_format(scene));
    let mut targets = vec![
        PlannedResource {
            what: format!("colour attachment ({samples} sample)"),
            bytes: pixels * bpp * samples,
        },
        PlannedResource {
            what: format!("depth attachment D32 ({samples} sample)"),
            bytes: pixels * 4 * samples,
        },
    ];
    if samples > 1 {
        targets.push(PlannedResource {
            what: "resolve attachment".into(),
            bytes: pixels * bpp,
        });
    }
    if reads_in_place && samples == 1 {
        targets[0].what = "colour attachment (1 sample, linear, read by the host in place)".into();
    } else {
        targets.push(PlannedResource {
            what: "readback buffer".into(),
            bytes: pixels * bpp,
        });
    }
    targets
}

fn size(bytes: u64) -> String {
    if bytes >= 1 << 20 {
        format!("{:.2} MiB", bytes as f64 / (1 << 20) as f64)
    } else if bytes >= 1 << 10 {
        format!("{:.1} KiB", bytes as f64 / 1024.0)
    } else {
        format!("{bytes} B")
    }
}

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "pipelines ({}):", self.pipelines.len())?;
        for p in &self.pipelines {
            writeln!(
                f,
                "  {}: {} ({} bytes per vertex){}",
                p.name,
                p.attributes.join(" + "),
                p.bytes_per_vertex,
                if p.textured { ", texture bound" } else { "" }
            )?;
        }
        writeln!(f, "uploads ({}):", size(self.upload_bytes()))?;
        for r in &self.uploads {
            writeln!(f, "  {}: {}", r.what, size(r.bytes))?;
        }
        writeln!(f, "targets:")?;
        for r in &self.targets {
            writeln!(f, "  {}: {}", r.what, size(r.bytes))?;
        }
        writeln!(f, "descriptor sets: {}", self.descriptor_sets)?;
        writeln!(f, "culling:")?;
        for (what, c) in &self.culling {
            let culled = match c.cull {
                Cull::None => "both sides drawn",
                Cull::Back => "back faces culled",
                Cull::Front => "front faces culled",
            };
            writeln!(f, "  {what}: {culled} ({c})")?;
        }
        write!(f, "GPU memory in total: {}", size(self.total_bytes()))
    }
}
