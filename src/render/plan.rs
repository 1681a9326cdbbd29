//! The render plan: from a scene, the device's capabilities and the options, everything a
//! render will create, as data — the budget's choice, every pipeline with its full key, every
//! buffer and image with its size and memory, descriptor sets, the target's attachments and
//! readback, and what each object culls and why. It is the one derivation: `prepare` creates
//! exactly what the plan lists (see `Renderer::prepare_plan`), `ashade render --explain` and
//! Python's `Renderer.plan` print it, and a test compares it with what the Vulkan layer counts.
//!
//! What a scene does not use is not built: texture coordinates only for textured or
//! normal-mapped objects, tangents only for normal-mapped ones, joints, weights and a joint
//! matrix buffer only for skinned ones, per-face data (the face normal
//! and centroid, on one provoking vertex per triangle) only for face shading, edge adjacency
//! only with silhouettes, a texture, normal map or material map binding only in the pipelines
//! that read them, a blending pipeline only for blended objects, one pipeline per distinct
//! key, a mesh shared by objects in one layout uploaded once — and no back face of a closed,
//! opaque mesh seen from outside.

use std::collections::HashMap;
use std::fmt;
use std::hash::Hash;
use std::sync::Arc;

use ash::vk;

use super::cull::{self, MeshFacts};
use super::pack::{edge_data, vertex_data};
use super::program::{
    output_format, sample_flags, uniform_stride, MeshPipeline, Outputs, PassKey, PipelineKind, VertexFormat,
};
use super::target::{ImageSpec, TargetSpec};
use super::{Cull, CullChoice, DrawOptions, NormalFormat, Readback, SceneAnalysis, FRAMES_IN_FLIGHT};
use crate::budget::{Budget, Choice};
use crate::scene::{Light, Object, Scene, Texture};
use crate::shading::name_of;
use crate::vk::{Device, SamplerDesc};
use crate::{Error, Result};

/// Bytes of one skinned object's joint matrices: the `Joints` block of `shaders/mesh.vert`.
pub(super) const JOINT_BLOCK: u64 = 64 * crate::mesh::MAX_JOINTS as u64;

/// Bytes of one morphed object's weights: the `Morph` block of `shaders/mesh.vert` (16 bytes),
/// padded to 256, the largest `minUniformBufferOffsetAlignment` Vulkan allows.
pub(super) const MORPH_BLOCK: u64 = 256;

/// How [`crate::Renderer::prepare_with`] lays a scene out.
#[derive(Clone, Copy, Debug, Default)]
pub struct PrepareOptions {
    /// How the frame reaches the host.
    pub readback: Readback,
    /// How normals are stored.
    pub normals: NormalFormat,
    /// Upload meshes to device-local memory through a staging buffer even where the host can
    /// write that memory in place: the path a discrete GPU takes, on any device.
    pub staged: bool,
    /// What its frames read back beyond colour: the output passes decide the render pass and
    /// so the pipelines prepared (a frame may still ask for others; they are built then).
    pub draw: DrawOptions,
    /// The error budget it follows (by default the scene's own `max_error`).
    pub budget: Budget,
}

/// Where a planned buffer lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Memory {
    /// Host-visible device memory the host writes in place (uniforms; meshes where the
    /// device's memory is mappable).
    Mapped,
    /// Device-local, filled by a copy from the staging buffer.
    Device,
    /// Host-visible, holding everything copied to device-local memory, freed after the copy.
    Staging,
    /// Written by the GPU, read by the host.
    Readback,
}

/// What a planned resource is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A `VkBuffer`.
    Buffer(Memory),
    /// A `VkImage` (a texture or an attachment).
    Image,
}

/// One GPU buffer or image the plan creates.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedResource {
    /// What it holds.
    pub what: String,
    /// Its size in bytes.
    pub bytes: u64,
    /// Buffer (and where) or image.
    pub kind: Kind,
}

/// One pipeline the plan creates.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedPipeline {
    /// Its full key in words, e.g. `pixel × phong, 1 light, back faces culled`.
    pub name: String,
    /// The vertex attributes, in order.
    pub attributes: Vec<&'static str>,
    /// Bytes per vertex.
    pub bytes_per_vertex: u32,
    /// Whether it binds a texture.
    pub textured: bool,
    /// Whether it binds a normal map.
    pub normal_mapped: bool,
    /// Whether it binds the material maps (metallic-roughness, occlusion, emissive).
    pub material_mapped: bool,
    /// Its vertex and fragment shaders (SPIR-V file names).
    pub shaders: (&'static str, &'static str),
    pub(super) key: (PipelineKind, PassKey),
}

/// One draw of the plan: which pipeline (its prepared kind, the cull mode left to each
/// frame), which object's uniforms, which mesh upload.
#[derive(Clone, Copy, Debug)]
pub(super) struct DrawItem {
    pub(super) kind: PipelineKind,
    pub(super) object: usize,
    pub(super) mesh: usize,
    pub(super) line_width: Option<f32>,
}

/// The contents of one mesh's buffers in one layout.
pub(super) struct MeshUpload {
    pub(super) vertices: Vec<u8>,
    /// `None` for silhouette lines, drawn without indices.
    pub(super) indices: Option<Vec<u32>>,
    /// Indices (or line vertices) drawn.
    pub(super) count: u32,
    /// Vertices in `vertices` (0 for silhouette lines: they are not mesh vertices).
    pub(super) mesh_vertices: usize,
}

/// One texture: its levels packed one after another, and its sampler.
pub(super) struct TextureUpload {
    pub(super) texture: Arc<Texture>,
    pub(super) bytes: Vec<u8>,
    /// Each level's byte offset in `bytes` and size, level 0 first.
    pub(super) levels: Vec<(u64, vk::Extent2D)>,
    pub(super) sampler: SamplerDesc,
}

/// Everything a render of one scene creates on the GPU, and why (see the module docs).
pub struct Plan {
    /// The scene as it is drawn: the budget's choice applied.
    pub(super) scene: Scene,
    /// The error budget's choice, where the scene or the options ask for one.
    pub budget: Option<Choice>,
    /// Pipelines, in the order they are first used.
    pub pipelines: Vec<PlannedPipeline>,
    /// The shader modules the pipelines use, each once.
    pub shader_modules: Vec<&'static str>,
    /// What `prepare` creates: uniform, vertex, index and edge buffers, textures and the
    /// staging buffer (their sum less staging is [`crate::Prepared::uploaded_bytes`]).
    pub uploads: Vec<PlannedResource>,
    /// What one frame slot's target holds: attachments and readback buffers, created at the
    /// first frame of this size and pass (a sequence keeps [`FRAMES_IN_FLIGHT`] slots).
    pub targets: Vec<PlannedResource>,
    /// Distinct samplers.
    pub samplers: usize,
    /// Descriptor sets per frame slot (`prepare` allocates them for every slot).
    pub descriptor_sets_per_slot: usize,
    /// Queue submissions `prepare` makes: one for all its copies, or none.
    pub upload_submissions: usize,
    /// Per object: its name and what its first frame culls, and why.
    pub culling: Vec<(String, CullChoice)>,
    pub(super) pass: PassKey,
    pub(super) meshes: Vec<MeshUpload>,
    pub(super) textures: Vec<TextureUpload>,
    /// Per object: what its pipeline binds at bindings 1 to 5, in `textures`: the base colour
    /// texture, the normal map, the metallic-roughness, occlusion and emissive maps.
    pub(super) object_textures: Vec<[Option<usize>; 5]>,
    /// Per object: where its joint matrices lie in each slot's joint buffer, in blocks of
    /// [`JOINT_BLOCK`] bytes (`None`: not skinned).
    pub(super) joint_slots: Vec<Option<u32>>,
    /// Per object: where its morph weights lie in each slot's morph buffer, in blocks of
    /// [`MORPH_BLOCK`] bytes (`None`: not morphed).
    pub(super) morph_slots: Vec<Option<u32>>,
    pub(super) draws: Vec<DrawItem>,
    pub(super) facts: Vec<Option<MeshFacts>>,
    pub(super) uniform_stride: u64,
    pub(super) staged: bool,
    /// The shadow pass, where the scene has shadows.
    pub shadows: Option<ShadowPlan>,
}

/// What a shadowed scene adds: per frame slot a depth atlas of every casting light's views
/// and their uniform block, drawn by one depth-only pipeline per casters' vertex stride.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowPlan {
    /// Resolution, kernel and casting lights (a scene drawn with it must have the same).
    pub settings: crate::scene::Shadows,
    /// Light views (a directional or spot light one, a point light six).
    pub views: usize,
    /// Tiles across and down the atlas.
    pub grid: (u32, u32),
    /// Per draw of the plan that casts (its index in `draws`).
    pub(super) casters: Vec<usize>,
}

impl ShadowPlan {
    /// The atlas's width and height in texels.
    pub fn atlas(&self) -> (u32, u32) {
        (
            self.grid.0 * self.settings.resolution,
            self.grid.1 * self.settings.resolution,
        )
    }
}

impl Plan {
    /// The scene the plan draws: the one given, with the budget's choice applied.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Bytes `prepare` writes into GPU buffers and images (the staging copy not counted twice).
    pub fn upload_bytes(&self) -> u64 {
        (self.uploads.iter())
            .filter(|r| r.kind != Kind::Buffer(Memory::Staging))
            .map(|r| r.bytes)
            .sum()
    }

    /// GPU memory held while the scene is drawn: uploads (not the staging buffer) and one
    /// frame slot's target.
    pub fn total_bytes(&self) -> u64 {
        self.upload_bytes() + self.targets.iter().map(|r| r.bytes).sum::<u64>()
    }

    /// How many of `kind` a first frame of this plan creates on a renderer that has built
    /// nothing yet: prepare's, and one frame slot's target.
    pub fn count(&self, kind: Kind) -> usize {
        self.uploads
            .iter()
            .chain(&self.targets)
            .filter(|r| r.kind == kind)
            .count()
    }

    /// Buffers of any memory a first frame creates.
    pub fn buffers(&self) -> usize {
        (self.uploads.iter().chain(&self.targets))
            .filter(|r| matches!(r.kind, Kind::Buffer(_)))
            .count()
    }

    /// Descriptor sets `prepare` allocates, in every frame slot.
    pub fn descriptor_sets(&self) -> usize {
        self.descriptor_sets_per_slot * FRAMES_IN_FLIGHT
    }
}

/// The plan for `scene` (already validated and budgeted) on `device` with `options`, its
/// meshes' culling facts from `analysis` where it analysed the same meshes.
pub(super) fn build(
    scene: Scene,
    budget: Option<Choice>,
    device: &Device,
    options: PrepareOptions,
    analysis: &SceneAnalysis,
) -> Result<Plan> {
    let pass = pass_for(&scene, device, options)?;
    let staged = options.staged || !device.mappable_device_memory;
    let stride = uniform_stride(device.limits.min_uniform_buffer_offset_alignment);
    let n = scene.objects.len();
    let mut b = Builder {
        max_texture: device.max_image_dimension(),
        ..Builder::default()
    };
    for slot in 0..FRAMES_IN_FLIGHT {
        b.uploads.push(PlannedResource {
            what: format!("uniforms, frame slot {slot}: {n} objects × {stride} B"),
            bytes: stride * n as u64,
            kind: Kind::Buffer(Memory::Mapped),
        });
    }
    // Per skinned object its joint matrices, per morphed object its weights, in a buffer
    // each per frame slot.
    let (mut joint_slots, mut morph_slots) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let (mut skinned, mut morphed) = (0, 0);
    for o in &scene.objects {
        joint_slots.push(o.skinned().then_some(skinned));
        skinned += o.skinned() as u32;
        morph_slots.push(o.morphed().then_some(morphed));
        morphed += o.morphed() as u32;
    }
    let posed = [
        (skinned, "joint matrices", "skinned", JOINT_BLOCK),
        (morphed, "morph weights", "morphed", MORPH_BLOCK),
    ];
    for (count, what, who, block) in posed {
        for slot in (0..FRAMES_IN_FLIGHT).filter(|_| count > 0) {
            b.uploads.push(PlannedResource {
                what: format!("{what}, frame slot {slot}: {count} {who} objects × {block} B"),
                bytes: block * count as u64,
                kind: Kind::Buffer(Memory::Mapped),
            });
        }
    }
    let aspect = scene.aspect();
    let mut sets = 0;
    let mut object_textures = Vec::with_capacity(n);
    for (k, object) in scene.objects.iter().enumerate() {
        // A plain set (silhouettes use it), and one with the textures where the mesh has any.
        sets += 1 + (object.shading.textured || object.normal_mapped() || object.deformed()) as usize;
        let fact = analysis.facts(k, object);
        let choice = cull::choose(object, fact.as_ref(), &scene.camera, aspect);
        b.facts.push(fact);
        b.culling
            .push((format!("object {} ({})", k + 1, object.mesh.name), choice));
        b.mesh(&scene, k, options, pass, choice.cull, staged)?;
        let base = match object.shading.textured {
            true => Some(b.texture(k, object)?),
            false => None,
        };
        let normal = match (object.normal_mapped(), &object.material.normal_map) {
            (true, Some(map)) => Some(b.upload(&map.texture)?),
            _ => None,
        };
        let mut bound = [base, normal, None, None, None];
        if let (true, Some(maps)) = (object.material_mapped(), &object.material.maps) {
            for (slot, t) in bound[2..]
                .iter_mut()
                .zip([&maps.metal_roughness, &maps.occlusion, &maps.emissive])
            {
                *slot = Some(b.upload(t)?);
            }
        }
        object_textures.push(bound);
    }
    // Silhouettes go last, over every surface.
    for (k, object) in scene.objects.iter().enumerate() {
        // The edge buffer holds the rest pose: a skinned or morphed mesh draws no silhouettes
        // (noted by `Scene::note_unapplied`).
        if let (Some(style), false) = (object.silhouettes, object.deformed()) {
            let widest = device.max_line_width();
            if style.width > widest {
                return Err(Error::limit(
                    "silhouette width",
                    style.width,
                    format!("at most {widest} px on this device (wideLines / lineWidthRange)"),
                ));
            }
            b.edges(k, object, style.width, pass, analysis, staged)?;
        }
    }
    let staging: u64 = (b.uploads.iter())
        .filter(|r| r.kind == Kind::Buffer(Memory::Device) || r.kind == Kind::Image)
        .map(|r| staging_span(r.bytes))
        .sum();
    if staging > 0 {
        b.uploads.push(PlannedResource {
            what: "staging: every device-local copy of this prepare, in one submission".into(),
            bytes: staging,
            kind: Kind::Buffer(Memory::Staging),
        });
    }
    // After the staging buffer: the shadow pass's atlases are drawn, not copied.
    let shadows = match scene.shadows {
        Some(settings) => {
            // An image of the device's largest side that a framebuffer can also cover.
            let l = &device.limits;
            let max = device.max_image_dimension();
            let most = (max.min(l.max_framebuffer_width), max.min(l.max_framebuffer_height));
            Some(b.shadows(&scene, settings, most, pass)?)
        }
        None => None,
    };
    // The frame's shadow set, in each slot.
    sets += shadows.is_some() as usize;
    let depth_read = options.draw.coverage || options.draw.depth && pass.samples == vk::SampleCountFlags::TYPE_1;

    let mut shader_modules = Vec::new();
    for p in &b.pipelines {
        for s in [p.shaders.0, p.shaders.1] {
            if !s.is_empty() && !shader_modules.contains(&s) {
                shader_modules.push(s);
            }
        }
    }
    Ok(Plan {
        budget,
        pipelines: b.pipelines,
        shader_modules,
        uploads: b.uploads,
        targets: target_resources(&TargetSpec::new(pass, depth_read), scene.size),
        samplers: b.samplers.len() + shadows.is_some() as usize,
        descriptor_sets_per_slot: sets,
        upload_submissions: (staging > 0) as usize,
        culling: b.culling,
        pass,
        meshes: b.meshes,
        textures: b.textures,
        object_textures,
        joint_slots,
        morph_slots,
        draws: b.draws,
        facts: b.facts,
        uniform_stride: stride,
        staged,
        shadows,
        scene,
    })
}

/// The images and buffers of the target `t` at `size`, as the plan lists them.
fn target_resources(t: &TargetSpec, size: (u32, u32)) -> Vec<PlannedResource> {
    let extent = vk::Extent2D {
        width: size.0,
        height: size.1,
    };
    let pixels = size.0 as u64 * size.1 as u64;
    let image = |s: &ImageSpec| PlannedResource {
        what: format!(
            "{} {:?}, {}{}",
            s.name,
            s.format,
            samples_words(s.samples),
            if s.host_readable {
                ", linear, read by the host in place"
            } else {
                ""
            }
        ),
        bytes: s.bytes(extent),
        kind: Kind::Image,
    };
    let buffer = |what: &str, bpp: u64| PlannedResource {
        what: what.into(),
        bytes: pixels * bpp,
        kind: Kind::Buffer(Memory::Readback),
    };
    let mut r = vec![image(&t.color), image(&t.depth)];
    r.extend(t.resolve.iter().map(image));
    r.extend(t.readback_bpp.map(|bpp| buffer("colour readback", bpp)));
    if t.depth_readback {
        r.push(buffer("depth readback", 4));
    }
    for p in t.passes.iter().flatten() {
        r.push(image(&p.attachment));
        r.extend(p.resolve.iter().map(image));
        r.push(buffer(&format!("{} readback", p.attachment.name), p.readback_bpp));
    }
    r
}

/// Bytes a copy of `bytes` takes in the staging buffer: each copy starts 16-byte aligned
/// (a multiple of every texel size copied).
pub(super) fn staging_span(bytes: u64) -> u64 {
    bytes.div_ceil(16) * 16
}

/// The render pass `scene` draws into on `device`, after checking its size, sample count and
/// output passes against it.
fn pass_for(scene: &Scene, device: &Device, options: PrepareOptions) -> Result<PassKey> {
    let (w, h) = scene.size;
    let max = device.max_image_dimension();
    if w > max || h > max {
        return Err(Error::limit(
            "output size",
            format!("{w}x{h}"),
            format!("1x1 to {max}x{max} (maxImageDimension2D of this device)"),
        ));
    }
    let format = output_format(scene);
    let samples = sample_flags(scene.samples)
        .ok_or_else(|| Error::limit("samples (MSAA)", scene.samples, "1, 2, 4, 8, 16, 32 or 64"))?;
    let supported = device.limits.framebuffer_color_sample_counts & device.limits.framebuffer_depth_sample_counts;
    if !supported.contains(samples) {
        return Err(Error::Unsupported(format!(
            "{} samples per pixel (colour and depth support {supported:?})",
            scene.samples
        )));
    }
    if scene.shades_per_sample() && !device.sample_rate_shading() {
        return Err(Error::Unsupported(
            "sample shading (the device lacks the sampleRateShading feature)".into(),
        ));
    }
    let host_read =
        options.readback == Readback::Auto && samples == vk::SampleCountFlags::TYPE_1 && device.host_target(format);
    let pass = PassKey {
        format,
        samples,
        host_read,
        outputs: Outputs::default(),
    };
    let pass = frame_pass(pass, options.draw);
    check_frame(pass, options.draw, device)?;
    Ok(pass)
}

/// An error where `device` cannot draw a frame with `options` in `pass`.
pub(super) fn check_frame(pass: PassKey, options: DrawOptions, device: &Device) -> Result<()> {
    if options.coverage && pass.samples != vk::SampleCountFlags::TYPE_1 {
        return Err(Error::Unsupported(
            "a coverage readback of a multisampled frame (render it at 1 sample)".into(),
        ));
    }
    if (pass.outputs.id || pass.outputs.depth) && !device.integer_color_samples.contains(pass.samples) {
        return Err(Error::Unsupported(format!(
            "{} samples of an integer colour attachment, which the id and multisampled depth passes need \
             (it supports {:?}); render them at 1 sample",
            pass.samples.as_raw(),
            device.integer_color_samples
        )));
    }
    Ok(())
}

/// The pass a frame drawn with `options` uses: `prepared`'s, with the output passes asked for.
pub(super) fn frame_pass(prepared: PassKey, options: DrawOptions) -> PassKey {
    PassKey {
        outputs: Outputs {
            normal: options.normal,
            id: options.id,
            // The depth attachment of a multisampled frame is not read back (Vulkan copies
            // no multisampled image): its depth pass comes from a fragment output instead.
            depth: options.depth && prepared.samples != vk::SampleCountFlags::TYPE_1,
        },
        ..prepared
    }
}

/// What `build` gathers object by object.
#[derive(Default)]
struct Builder {
    pipelines: Vec<PlannedPipeline>,
    uploads: Vec<PlannedResource>,
    meshes: Vec<MeshUpload>,
    /// Per (mesh, vertex format; `None` for silhouette edges): its index in `meshes`, or
    /// `None` when it has nothing to draw.
    mesh_index: HashMap<(*const crate::mesh::Mesh, Option<VertexFormat>), Option<usize>>,
    textures: Vec<TextureUpload>,
    texture_index: HashMap<*const Texture, Option<usize>>,
    samplers: Vec<SamplerDesc>,
    draws: Vec<DrawItem>,
    facts: Vec<Option<MeshFacts>>,
    culling: Vec<(String, CullChoice)>,
    /// The device's maxImageDimension2D.
    max_texture: u32,
}

impl Builder {
    fn pipeline(&mut self, kind: PipelineKind, pass: PassKey) -> Result<()> {
        if self.pipelines.iter().any(|p| p.key == (kind, pass)) {
            return Ok(());
        }
        let program = kind.program(pass)?;
        let (name, attributes, textured, normal_mapped, material_mapped) = match kind {
            PipelineKind::Mesh(m) => (
                pipeline_name(m),
                m.format.attribute_names(),
                m.shading.textured,
                m.format.tangents,
                m.maps,
            ),
            PipelineKind::Edges => (
                "silhouette edges".into(),
                vec!["position", "edge midpoint", "face normal 0", "face normal 1"],
                false,
                false,
                false,
            ),
            PipelineKind::Shadow { .. } => {
                let bias = format!(
                    "depth bias {} × slope + {} units",
                    crate::scene::Shadows::SLOPE_BIAS,
                    crate::scene::Shadows::CONSTANT_BIAS
                );
                (
                    format!("shadow pass: casters' depth, both sides drawn, {bias}"),
                    vec!["position"],
                    false,
                    false,
                    false,
                )
            }
        };
        self.pipelines.push(PlannedPipeline {
            name,
            attributes,
            bytes_per_vertex: program.2.stride,
            textured,
            normal_mapped,
            material_mapped,
            shaders: (program.0, program.1),
            key: (kind, pass),
        });
        Ok(())
    }

    /// Object `k`'s surface: its pipeline for the first frame's cull mode, and its vertex
    /// buffers, shared with every object of the same mesh and vertex format.
    fn mesh(
        &mut self,
        scene: &Scene,
        k: usize,
        options: PrepareOptions,
        pass: PassKey,
        cull: Cull,
        staged: bool,
    ) -> Result<()> {
        let object = &scene.objects[k];
        let format = VertexFormat {
            tangents: object.normal_mapped(),
            skinned: object.skinned(),
            morphed: object.morphed(),
            ..VertexFormat::new(
                object.shading,
                scene.has_point_light(),
                object.mesh.colors.is_some(),
                options.normals,
            )
        };
        // The draw's cull mode and projection are each frame's (see `submit_frame`); the
        // prepared kind has neither.
        let prepared = MeshPipeline {
            shading: object.shading,
            lights: scene.lights.len() as u32,
            cull: Cull::None,
            format,
            // A flat colour without a texture is the same at every sample: shaded once (under
            // shadows its shadow's edge is then per pixel, not per sample).
            per_sample: scene.shades_per_sample() && (format.textured || !format.face),
            alpha_mask: format.textured && object.material.alpha_cutoff.is_some(),
            attenuated: scene.lights.iter().any(|l| !matches!(l, Light::Directional { .. })),
            orthographic: false,
            maps: object.material_mapped(),
            blend: object.material.blend.is_some(),
            shadow_taps: scene.shadows.map_or(0, |s| s.kernel),
        };
        let first = MeshPipeline {
            cull,
            orthographic: scene.camera.ortho.is_some(),
            ..prepared
        };
        self.pipeline(PipelineKind::Mesh(first), pass)?;
        let key = (Arc::as_ptr(&object.mesh), Some(format));
        let memory = if staged { Memory::Device } else { Memory::Mapped };
        let (uploads, meshes) = (&mut self.uploads, &mut self.meshes);
        let mesh = shared(&mut self.mesh_index, meshes, key, || {
            let packed = vertex_data(&object.mesh, format)?;
            // Flat shading drops degenerate triangles; a mesh of nothing else draws nothing
            // (as its other modes draw nothing visible), with no zero-sized buffer.
            if packed.vertices == 0 || packed.indices.is_empty() {
                return Ok(None);
            }
            let stride = format.layout().stride;
            let per_triangle = match format.face {
                true => format!(
                    " ({:.2} per triangle, each triangle's first its own provoking vertex)",
                    packed.vertices as f64 / (packed.indices.len() / 3).max(1) as f64
                ),
                false => String::new(),
            };
            let vertices: Vec<u8> = bytemuck::cast_slice(&packed.data).to_vec();
            uploads.push(PlannedResource {
                what: format!(
                    "{}: {} vertices × {stride} B{per_triangle}",
                    object.mesh.name, packed.vertices
                ),
                bytes: vertices.len() as u64,
                kind: Kind::Buffer(memory),
            });
            uploads.push(PlannedResource {
                what: format!("{}: {} indices × 4 B", object.mesh.name, packed.indices.len()),
                bytes: packed.indices.len() as u64 * 4,
                kind: Kind::Buffer(memory),
            });
            Ok(Some(MeshUpload {
                vertices,
                count: packed.indices.len() as u32,
                indices: Some(packed.indices),
                mesh_vertices: packed.vertices,
            }))
        })?;
        if let Some(mesh) = mesh {
            self.draws.push(DrawItem {
                kind: PipelineKind::Mesh(prepared),
                object: k,
                mesh,
                line_width: None,
            });
        }
        Ok(())
    }

    /// Object `k`'s texture, uploaded once however many materials share it; its index.
    fn texture(&mut self, k: usize, object: &Object) -> Result<usize> {
        let t = object.material.texture.as_ref().ok_or_else(|| Error::Scene {
            path: None,
            message: format!("object {}: textured shading without a texture", k + 1),
        })?;
        self.upload(t)
    }

    /// Texture `t`, uploaded once however many materials (or maps) share it; its index.
    fn upload(&mut self, t: &Arc<Texture>) -> Result<usize> {
        let max = self.max_texture;
        if t.width > max || t.height > max {
            return Err(Error::Image {
                path: t.name.clone().into(),
                message: format!(
                    "texture is {}x{}, larger than this device's maxImageDimension2D {max}",
                    t.width, t.height
                ),
            });
        }
        let (uploads, textures) = (&mut self.uploads, &mut self.textures);
        let index = shared(&mut self.texture_index, textures, Arc::as_ptr(t), || {
            let extent = vk::Extent2D {
                width: t.width,
                height: t.height,
            };
            let chain = match t.sampling.mipmaps {
                Some(_) => t.mip_chain(),
                None => Vec::new(),
            };
            // Level 0, then the chain, packed one after another (RGBA8 rows stay 4-byte aligned).
            let mut bytes = t.rgba.clone();
            let mut levels = vec![(0u64, extent)];
            for (width, height, texels) in &chain {
                levels.push((
                    bytes.len() as u64,
                    vk::Extent2D {
                        width: *width,
                        height: *height,
                    },
                ));
                bytes.extend_from_slice(texels);
            }
            uploads.push(PlannedResource {
                what: format!(
                    "texture {} ({}x{} {}, {} level{})",
                    t.name,
                    t.width,
                    t.height,
                    if t.srgb { "RGBA8 sRGB" } else { "RGBA8" },
                    levels.len(),
                    if levels.len() == 1 { "" } else { "s" }
                ),
                bytes: bytes.len() as u64,
                kind: Kind::Image,
            });
            Ok(Some(TextureUpload {
                texture: t.clone(),
                bytes,
                levels,
                sampler: sampler_desc(&t.sampling),
            }))
        })?
        .ok_or(Error::Internal("a texture with nothing to upload".into()))?;
        let desc = self.textures[index].sampler;
        if !self.samplers.contains(&desc) {
            self.samplers.push(desc);
        }
        Ok(index)
    }

    /// The shadow pass of `scene` under `settings`: its views, the casters' draws, a
    /// depth-only pipeline per casters' vertex stride, and per frame slot the atlas (at most
    /// `max` texels a side) and the views' uniform block.
    fn shadows(
        &mut self,
        scene: &Scene,
        settings: crate::scene::Shadows,
        max: (u32, u32),
        pass: PassKey,
    ) -> Result<ShadowPlan> {
        let views = settings.views(scene).len();
        let plan = ShadowPlan {
            settings,
            views,
            grid: crate::scene::shadows::atlas_grid(views),
            casters: Vec::new(),
        };
        let (w, h) = plan.atlas();
        if w > max.0 || h > max.1 {
            let what = format!("shadow atlas ({views} views of {}²)", settings.resolution);
            let rule = format!("at most {}x{} on this device: a smaller --shadow-map", max.0, max.1);
            return Err(Error::limit(&what, format!("{w}x{h}"), rule));
        }
        let mut casters = Vec::new();
        for (i, d) in self.draws.iter().enumerate() {
            if let PipelineKind::Mesh(m) = d.kind {
                if crate::scene::shadows::casts_shadow(&scene.objects[d.object]) {
                    casters.push((i, m.format.layout().stride));
                }
            }
        }
        for &(_, stride) in &casters {
            self.pipeline(PipelineKind::Shadow { stride }, pass)?;
        }
        for slot in 0..FRAMES_IN_FLIGHT {
            self.uploads.push(PlannedResource {
                what: format!(
                    "shadow atlas, frame slot {slot}: {w}x{h} D32_SFLOAT, {views} light view{} of {}² texels",
                    if views == 1 { "" } else { "s" },
                    settings.resolution
                ),
                bytes: w as u64 * h as u64 * 4,
                kind: Kind::Image,
            });
            self.uploads.push(PlannedResource {
                what: format!("shadow views, frame slot {slot}: {views} matrices and tiles"),
                bytes: super::shadow::BLOCK,
                kind: Kind::Buffer(Memory::Mapped),
            });
        }
        Ok(ShadowPlan {
            casters: casters.into_iter().map(|c| c.0).collect(),
            ..plan
        })
    }

    /// Object `k`'s silhouette edges, `width` px wide: one line list per mesh (none for a mesh
    /// without edges).
    fn edges(
        &mut self,
        k: usize,
        object: &Object,
        width: f32,
        pass: PassKey,
        analysis: &SceneAnalysis,
        staged: bool,
    ) -> Result<()> {
        self.pipeline(PipelineKind::Edges, pass)?;
        let key = (Arc::as_ptr(&object.mesh), None);
        let memory = if staged { Memory::Device } else { Memory::Mapped };
        let (uploads, meshes) = (&mut self.uploads, &mut self.meshes);
        let mesh = shared(&mut self.mesh_index, meshes, key, || {
            let data = match analysis.edges(&object.mesh) {
                Some(edges) => edge_data(&edges),
                None => edge_data(&crate::mesh::edges(&object.mesh)),
            };
            if data.is_empty() {
                return Ok(None);
            }
            let stride = super::edge_layout().stride;
            let lines = (data.len() / 12) as u32;
            uploads.push(PlannedResource {
                what: format!("{}: {} edges × 2 vertices × {stride} B", object.mesh.name, lines / 2),
                bytes: data.len() as u64 * 4,
                kind: Kind::Buffer(memory),
            });
            Ok(Some(MeshUpload {
                vertices: bytemuck::cast_slice(&data).to_vec(),
                indices: None,
                count: lines,
                mesh_vertices: 0,
            }))
        })?;
        if let Some(mesh) = mesh {
            self.draws.push(DrawItem {
                kind: PipelineKind::Edges,
                object: k,
                mesh,
                line_width: Some(width),
            });
        }
        Ok(())
    }
}

/// The one dedupe of uploads: the index in `items` of what `key` names, made by `make` the
/// first time (`None`: nothing to upload, remembered as such).
fn shared<K: Eq + Hash, T>(
    index: &mut HashMap<K, Option<usize>>,
    items: &mut Vec<T>,
    key: K,
    make: impl FnOnce() -> Result<Option<T>>,
) -> Result<Option<usize>> {
    if let Some(&i) = index.get(&key) {
        return Ok(i);
    }
    let i = make()?.map(|item| {
        items.push(item);
        items.len() - 1
    });
    index.insert(key, i);
    Ok(i)
}

/// The Vulkan sampler of a texture's sampling (a renderer keeps one per distinct kind).
fn sampler_desc(s: &crate::scene::Sampling) -> SamplerDesc {
    use crate::scene::Wrap;
    let filter = |nearest| {
        if nearest {
            vk::Filter::NEAREST
        } else {
            vk::Filter::LINEAR
        }
    };
    let wrap = |w| match w {
        Wrap::Repeat => vk::SamplerAddressMode::REPEAT,
        Wrap::ClampToEdge => vk::SamplerAddressMode::CLAMP_TO_EDGE,
        Wrap::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
    };
    SamplerDesc {
        mag: filter(s.nearest_mag),
        min: filter(s.nearest_min),
        mipmap: s.mipmaps.map(|linear| {
            if linear {
                vk::SamplerMipmapMode::LINEAR
            } else {
                vk::SamplerMipmapMode::NEAREST
            }
        }),
        wrap: s.wrap.map(wrap),
    }
}

/// A mesh pipeline's full key in words, e.g. `pixel × phong, 1 light, back faces culled`.
fn pipeline_name(m: MeshPipeline) -> String {
    let s = m.shading;
    let mut name = format!(
        "{} × {}{}{}{}{}, {} light{}, {}",
        name_of(&s.interpolation),
        name_of(&s.model),
        if s.textured { " × texture" } else { "" },
        if m.format.colors { " × vertex colour" } else { "" },
        if m.format.tangents { " × normal map" } else { "" },
        if m.maps { " × material maps" } else { "" },
        m.lights,
        if m.lights == 1 { "" } else { "s" },
        cull_words(m.cull),
    );
    if m.per_sample {
        name.push_str(", shaded per sample");
    }
    if m.alpha_mask {
        name.push_str(", alpha mask");
    }
    if m.attenuated {
        name.push_str(", attenuated lights");
    }
    if m.blend {
        name.push_str(", blended back to front");
    }
    if m.format.skinned {
        name.push_str(", skinned by its joint matrices");
    }
    if m.format.morphed {
        name.push_str(", morphed by its weights");
    }
    if m.orthographic {
        name.push_str(", orthographic");
    }
    if m.shadow_taps > 0 {
        let k = m.shadow_taps;
        name.push_str(&format!(", shadow maps ({k}×{k} PCF)"));
    }
    name
}

/// `1 sample`, `4 samples`.
pub(super) fn samples_words(samples: vk::SampleCountFlags) -> String {
    let n = samples.as_raw();
    format!("{n} sample{}", if n == 1 { "" } else { "s" })
}

fn cull_words(c: Cull) -> &'static str {
    match c {
        Cull::None => "both sides drawn",
        Cull::Back => "back faces culled",
        Cull::Front => "front faces culled",
    }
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

fn kind_words(k: Kind) -> &'static str {
    match k {
        Kind::Buffer(Memory::Mapped) => "buffer, mapped",
        Kind::Buffer(Memory::Device) => "buffer, device-local",
        Kind::Buffer(Memory::Staging) => "buffer, staging",
        Kind::Buffer(Memory::Readback) => "buffer, readback",
        Kind::Image => "image",
    }
}

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = &self.pass;
        let mut outputs: Vec<&str> = vec!["colour"];
        for (on, name) in [
            (p.outputs.normal, "normal"),
            (p.outputs.id, "id"),
            (p.outputs.depth, "depth bits"),
        ] {
            if on {
                outputs.push(name);
            }
        }
        writeln!(
            f,
            "render pass: {:?}, {}, {}; outputs {}",
            p.format,
            samples_words(p.samples),
            if p.host_read {
                "read by the host in place"
            } else {
                "copied to a readback buffer"
            },
            outputs.join(" + ")
        )?;
        writeln!(f, "pipelines ({}):", self.pipelines.len())?;
        for p in &self.pipelines {
            writeln!(
                f,
                "  {}: {} ({} bytes per vertex){}{}{}; {}{}{}",
                p.name,
                p.attributes.join(" + "),
                p.bytes_per_vertex,
                if p.textured { ", texture bound" } else { "" },
                if p.normal_mapped { ", normal map bound" } else { "" },
                if p.material_mapped { ", material maps bound" } else { "" },
                p.shaders.0,
                if p.shaders.1.is_empty() { "" } else { " + " },
                p.shaders.1,
            )?;
        }
        writeln!(f, "shader modules: {}", self.shader_modules.len())?;
        writeln!(f, "uploads ({}):", size(self.upload_bytes()))?;
        for r in &self.uploads {
            writeln!(f, "  {}: {} ({})", r.what, size(r.bytes), kind_words(r.kind))?;
        }
        writeln!(f, "upload submissions: {}", self.upload_submissions)?;
        writeln!(f, "target, per frame slot:")?;
        for r in &self.targets {
            writeln!(f, "  {}: {} ({})", r.what, size(r.bytes), kind_words(r.kind))?;
        }
        if let Some(s) = &self.shadows {
            let k = s.settings.kernel;
            let (w, h) = s.atlas();
            writeln!(
                f,
                "shadow pass, each frame before the colour pass: {} light view{} of {}² texels in a {w}x{h} atlas ({}x{} tiles), {} caster draw{}; {k}×{k} PCF",
                s.views,
                if s.views == 1 { "" } else { "s" },
                s.settings.resolution,
                s.grid.0,
                s.grid.1,
                s.casters.len(),
                if s.casters.len() == 1 { "" } else { "s" },
            )?;
        }
        writeln!(f, "samplers: {}", self.samplers)?;
        writeln!(
            f,
            "descriptor sets: {} per frame slot × {FRAMES_IN_FLIGHT} slots = {}",
            self.descriptor_sets_per_slot,
            self.descriptor_sets()
        )?;
        writeln!(f, "culling:")?;
        for (what, c) in &self.culling {
            writeln!(f, "  {what}: {} ({c})", cull_words(c.cull))?;
        }
        write!(f, "GPU memory in total: {}", size(self.total_bytes()))
    }
}
