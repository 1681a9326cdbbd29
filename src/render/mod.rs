//! The frame: turn a [`Scene`] into GPU buffers once ([`Renderer::prepare`]), then draw and
//! read back as often as wanted ([`Renderer::draw`]).
//!
//! Design: the renderer owns the device, a command buffer and fence per frame in flight
//! ([`FRAMES_IN_FLIGHT`]), the descriptor set layouts, one render pass per (colour format,
//! sample count), one pipeline per (shading, light count, cull mode, pass) — created the first
//! time a scene needs it and reused afterwards — and the attachments of the last output size
//! per frame slot. A [`Prepared`] scene owns its vertex, index and uniform buffers, and what
//! it learnt about each mesh (closed or not, bounds), from which each frame decides, for its
//! camera, which faces it may cull ([`cull`]). Nothing is created per frame in `draw` unless
//! the output size, the format or a cull decision changed.

mod cull;
mod pack;

pub(crate) use cull::{choose as choose_cull, MeshFacts};
pub use cull::{Cull, CullChoice, CullPolicy, CullReason};
pub(crate) use pack::{edge_layout, Provoking, VertexFormat};
pub use pack::{FlatLayout, NormalFormat};
// `Readback` is defined below, beside the pass key it is part of.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::DMat4;

use crate::scene::{Light, Object, Scene, Texture, MAX_LIGHTS};
use crate::shading::Shading;
use pack::{edge_data, vertex_data};

use crate::vk::{
    self as gpu, Buffer, BufferDesc, Commands, DescriptorPool, DescriptorSetLayout, Device, DeviceSelector,
    FrameRecording, Framebuffer, GraphicsPipelineDesc, Image, ImageDesc, Instance, InstanceDesc, MemoryUse, Pipeline,
    PipelineLayout, RecordedDraw, RenderPass, Sampler, ShaderModule, ValidationLog,
};
use crate::{Error, Frame, Result};

// The SPIR-V compiled by build.rs: `SPIRV`, (file name, bytes) for every stage and variant.
include!(concat!(env!("OUT_DIR"), "/spirv.rs"));

/// Frames a sequence keeps in flight: while one is read back and encoded, the next renders.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// What a render pass (and so a pipeline and a target) is made for: colour format, samples,
/// and whether the host reads the colour attachment in place (see [`Readback`]).
type PassKey = (vk::Format, vk::SampleCountFlags, bool);

/// How a frame's pixels reach the host.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Readback {
    /// Where the device's memory is the host's (a CPU device such as lavapipe) and the format
    /// allows it, a single-sample frame is rendered into a linear, mapped image the host reads
    /// in place; elsewhere, as `Copy`.
    #[default]
    Auto,
    /// The colour attachment is copied into a host-visible buffer after the pass.
    Copy,
}

/// What a pipeline draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum PipelineKind {
    /// A shaded mesh.
    Mesh(MeshPipeline),
    /// Silhouette edges.
    Edges,
}

/// What a mesh pipeline is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct MeshPipeline {
    shading: Shading,
    /// Lights (a specialization constant).
    lights: u32,
    /// Faces culled.
    cull: Cull,
    /// What each vertex carries (attributes, shader variant).
    format: VertexFormat,
}

impl PipelineKind {
    /// Which of the renderer's two pipeline layouts it uses (1: with a texture).
    fn layout(self) -> usize {
        match self {
            PipelineKind::Mesh(m) if m.shading.textured => 1,
            _ => 0,
        }
    }
}

/// How to create a renderer.
#[derive(Clone, Debug, Default)]
pub struct RendererDesc {
    /// Which physical device.
    pub device: DeviceSelector,
    /// Turn on the validation layer and count its messages.
    pub validation: bool,
}

impl RendererDesc {
    /// The default device, with validation when `ASHADE_VALIDATION=1`.
    pub fn from_env() -> RendererDesc {
        RendererDesc {
            device: DeviceSelector::Best,
            validation: std::env::var("ASHADE_VALIDATION").is_ok_and(|v| v == "1"),
        }
    }
}

/// Per-draw uniform block; mirrors `Draw` in shaders/common.glsl (std140, vec4/mat4 only).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct DrawUniforms {
    model: [f32; 16],
    view_proj: [f32; 16],
    normal_matrix: [f32; 16],
    light_vec: [[f32; 4]; MAX_LIGHTS],
    light_color: [[f32; 4]; MAX_LIGHTS],
    ambient: [f32; 4],
    albedo: [f32; 4],
    specular: [f32; 4],
    gooch: [f32; 4],
    edge_color: [f32; 4],
}

fn rgb1(c: [f32; 3], w: f32) -> [f32; 4] {
    [c[0], c[1], c[2], w]
}

impl DrawUniforms {
    fn new(scene: &Scene, object: &Object) -> Result<DrawUniforms> {
        let cam = &scene.camera;
        let aspect = scene.size.0 as f64 / scene.size.1 as f64;
        // Camera-relative in f64: subtract the eye before anything becomes f32.
        let model = DMat4::from_translation(-cam.eye) * object.transform;
        let normal = DMat4::from_mat3(object.normal_matrix()?);
        let (mut light_vec, mut light_color) = ([[0.0; 4]; MAX_LIGHTS], [[0.0; 4]; MAX_LIGHTS]);
        for (k, light) in scene.lights.iter().take(MAX_LIGHTS).enumerate() {
            light_vec[k] = match *light {
                Light::Directional { direction, .. } => direction.extend(0.0),
                Light::Point { position, .. } => (position - cam.eye).extend(1.0),
            }
            .as_vec4()
            .to_array();
            light_color[k] = rgb1(light.color(), 0.0);
        }
        let m = &object.material;
        let f32m = |m: DMat4| m.as_mat4().to_cols_array();
        Ok(DrawUniforms {
            model: f32m(model),
            view_proj: f32m(cam.view_projection(aspect)),
            normal_matrix: f32m(normal),
            light_vec,
            light_color,
            ambient: rgb1(scene.ambient, 0.0),
            albedo: rgb1(m.color, 1.0),
            specular: rgb1(m.specular, m.shininess),
            gooch: [m.gooch.b, m.gooch.y, m.gooch.alpha, m.gooch.beta],
            edge_color: rgb1(object.silhouettes.map_or([0.0; 3], |s| s.color), 1.0),
        })
    }
}

/// One draw of a prepared scene: which pipeline, which buffers.
struct DrawItem {
    kind: PipelineKind,
    object: usize,
    mesh: usize,
    line_width: Option<f32>,
}

/// The GPU copy of one mesh in one vertex layout.
struct MeshBuffers {
    vertices: Buffer,
    indices: Option<Buffer>,
    count: u32,
}

/// How [`Renderer::prepare_with`] lays a scene out: the defaults are the fast, exact choices;
/// the others exist to measure against them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PrepareOptions {
    /// Whether closed meshes may be culled.
    pub culling: CullPolicy,
    /// Flat shading's vertex layout.
    pub flat: FlatLayout,
    /// How the frame reaches the host.
    pub readback: Readback,
    /// How normals are stored.
    pub normals: NormalFormat,
}

/// What preparing learns about a scene's meshes on the CPU alone — whether each is closed,
/// and its bounds — so that it can be computed while the renderer is being created (the
/// `ashade` binary does) and handed to [`Renderer::prepare_analysed`].
pub struct SceneAnalysis {
    /// Per object: the mesh analysed and what was learnt (`None`: not needed).
    objects: Vec<(Arc<crate::mesh::Mesh>, Option<MeshFacts>)>,
    took: Duration,
}

impl SceneAnalysis {
    /// Analyses every mesh of `scene` that `policy` may cull (each distinct mesh once).
    pub fn of(scene: &Scene, policy: CullPolicy) -> SceneAnalysis {
        let started = Instant::now();
        let mut seen: HashMap<*const crate::mesh::Mesh, MeshFacts> = HashMap::new();
        let objects = scene
            .objects
            .iter()
            .map(|o| {
                let facts = (policy == CullPolicy::Auto && o.double_sided != Some(true)).then(|| {
                    *seen
                        .entry(Arc::as_ptr(&o.mesh))
                        .or_insert_with(|| MeshFacts::of(&o.mesh))
                });
                (o.mesh.clone(), facts)
            })
            .collect();
        SceneAnalysis {
            objects,
            took: started.elapsed(),
        }
    }

    /// How long the analysis took.
    pub fn took(&self) -> Duration {
        self.took
    }

    /// Object `k`'s facts, if it was analysed with this very mesh; else analysed now.
    pub(crate) fn facts(&self, k: usize, object: &Object, policy: CullPolicy) -> Option<MeshFacts> {
        if policy == CullPolicy::Off || object.double_sided == Some(true) {
            return None;
        }
        match self.objects.get(k) {
            Some((mesh, Some(f))) if Arc::ptr_eq(mesh, &object.mesh) => Some(*f),
            _ => Some(MeshFacts::of(&object.mesh)),
        }
    }
}

/// A scene uploaded to the GPU, ready to be drawn any number of times.
pub struct Prepared {
    draws: Vec<DrawItem>,
    /// Per object: what its mesh's closure and bounds allow (`None` when culling is off).
    facts: Vec<Option<MeshFacts>>,
    /// Per frame-in-flight slot, per object: the faces its frame culls, and why.
    culls: [Vec<CullChoice>; FRAMES_IN_FLIGHT],
    culling: CullPolicy,
    /// Vertices uploaded for mesh draws (not silhouettes).
    mesh_vertices: usize,
    meshes: Vec<MeshBuffers>,
    /// Per object: its descriptor set for each pipeline layout it is drawn with (see
    /// `PipelineKind::layout`), and its dynamic uniform offset.
    sets: Vec<([vk::DescriptorSet; 2], u32)>,
    // Read by the GPU through the sets.
    uniforms: Buffer,
    /// Bytes between consecutive objects' uniform blocks.
    uniform_stride: u64,
    /// Bytes between the blocks of one frame-in-flight slot and the next.
    slot_bytes: u64,
    _textures: Vec<Image>,
    // Frees the sets.
    _pool: DescriptorPool,
    extent: vk::Extent2D,
    pass: PassKey,
    clear: [f32; 4],
    triangles: usize,
    uploaded_bytes: u64,
}

impl Prepared {
    /// Bytes copied into GPU buffers and images for this scene.
    pub fn uploaded_bytes(&self) -> u64 {
        self.uploaded_bytes
    }

    /// Triangles drawn per frame.
    pub fn triangles(&self) -> usize {
        self.triangles
    }

    /// Vertices in the scene's mesh buffers (silhouette lines not counted).
    pub fn mesh_vertices(&self) -> usize {
        self.mesh_vertices
    }

    /// Whether its frames are read from the colour image in place (see [`Readback`]).
    pub fn reads_in_place(&self) -> bool {
        self.pass.2
    }

    /// Per object: what the last frame written culled, and why.
    pub fn culling(&self) -> &[CullChoice] {
        &self.culls[0]
    }
}

/// The attachments and readback buffer for one output size and format.
struct Target {
    extent: vk::Extent2D,
    pass: PassKey,
    // Drop order: framebuffer before the images it refers to.
    framebuffer: Framebuffer,
    color: Image,
    /// The single-sample image a multisampled colour is resolved into.
    resolve: Option<Image>,
    depth: Image,
    /// `None` when the host reads `color` in place.
    readback: Option<Buffer>,
    /// Allocated the first time a frame asks for coverage.
    depth_readback: Option<Buffer>,
}

/// What a frame reads back beyond its colour.
#[derive(Clone, Copy, Debug, Default)]
pub struct DrawOptions {
    /// Also read the depth attachment back, as a coverage mask (single-sample frames only).
    pub coverage: bool,
    /// Record no draws: the clear, the copy and the readback alone (the frame's fixed cost).
    pub clear_only: bool,
}

/// The offscreen renderer.
pub struct Renderer {
    // Field order is drop order: everything that holds an `Arc<Device>` goes first.
    /// Per frame in flight, the attachments and readback buffers of the last two (size, pass)
    /// drawn — two, so that A/B runs alternating between them do not rebuild targets per frame.
    targets: [Vec<Target>; FRAMES_IN_FLIGHT],
    pipelines: HashMap<(PipelineKind, PassKey), Pipeline>,
    sampler: Option<Sampler>,
    passes: HashMap<PassKey, RenderPass>,
    modules: HashMap<&'static str, ShaderModule>,
    /// Index 0: the uniform block alone; index 1: uniforms + the texture. Two layouts rather
    /// than one with an unwritten texture binding, which crashes lavapipe (Mesa 22.3).
    layouts: [(PipelineLayout, DescriptorSetLayout); 2],
    /// One command buffer and fence per frame in flight; slot 0 also uploads textures.
    commands: Vec<Commands>,
    pipelines_created: usize,
    /// The latest duration of each stage (see [`Renderer::stage_times`]).
    stage_times: Vec<(&'static str, Duration)>,
    device: Arc<Device>,
    log: Arc<ValidationLog>,
}

impl Renderer {
    /// Creates instance, device and the long-lived objects.
    pub fn new(desc: &RendererDesc) -> Result<Renderer> {
        let started = Instant::now();
        let instance = Instance::new(&InstanceDesc {
            validation: desc.validation,
        })?;
        let log = instance.validation_log();
        let instance_time = started.elapsed();
        let device = Device::new(&instance, &desc.device)?;
        let ubo = vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT);
        let texture = vk::DescriptorSetLayoutBinding::default()
            .binding(1)
            .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::FRAGMENT);
        let plain = DescriptorSetLayout::new(&device, &[ubo], "uniforms set layout")?;
        let textured = DescriptorSetLayout::new(&device, &[ubo, texture], "textured set layout")?;
        let layouts = [
            (
                PipelineLayout::new(&device, &[&plain], "uniforms pipeline layout")?,
                plain,
            ),
            (
                PipelineLayout::new(&device, &[&textured], "textured pipeline layout")?,
                textured,
            ),
        ];
        Ok(Renderer {
            targets: std::array::from_fn(|_| Vec::new()),
            pipelines: HashMap::new(),
            sampler: None,
            passes: HashMap::new(),
            modules: HashMap::new(),
            layouts,
            commands: (0..FRAMES_IN_FLIGHT)
                .map(|_| Commands::new(&device))
                .collect::<Result<_>>()?,
            pipelines_created: 0,
            stage_times: vec![
                ("instance", instance_time),
                ("device", started.elapsed() - instance_time),
            ],
            device,
            log,
        })
    }

    /// How long each stage of the renderer's work took the last time it ran: `instance`,
    /// `device` (with the long-lived objects), `pipelines`, `adjacency` (closure and
    /// silhouette edges), `upload`, `frame on the device` and `readback`.
    pub fn stage_times(&self) -> &[(&'static str, Duration)] {
        &self.stage_times
    }

    fn record_stage(&mut self, stage: &'static str, took: Duration) {
        match self.stage_times.iter_mut().find(|(s, _)| *s == stage) {
            Some(entry) => entry.1 = took,
            None => self.stage_times.push((stage, took)),
        }
    }

    /// The device in use.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Validation counters; stay readable after the renderer is dropped, and then include
    /// what the layer reported while the device was destroyed (leaks).
    pub fn validation_log(&self) -> Arc<ValidationLog> {
        self.log.clone()
    }

    /// What preparing `scene` on this device will build (see [`crate::plan`]).
    pub fn plan(&self, scene: &Scene) -> crate::plan::Plan {
        let format = output_format(scene);
        crate::plan::plan_on(
            scene,
            self.device.limits.min_uniform_buffer_offset_alignment,
            self.device.host_target(format),
        )
    }

    /// Re-writes the uniforms of a prepared scene from `scene` — camera, lights, transforms
    /// and material numbers — without uploading meshes again or creating anything: what an
    /// animation or a turntable changes between frames. `scene` must have the objects `p` was
    /// prepared from (same count, same meshes and modes).
    pub fn update(&mut self, p: &mut Prepared, scene: &Scene) -> Result<()> {
        scene.validate()?;
        if scene.objects.len() != p.sets.len() || (scene.size.0, scene.size.1) != (p.extent.width, p.extent.height) {
            return Err(Error::Scene {
                path: None,
                message: "update: the scene differs from the one prepared (objects or size); prepare it instead".into(),
            });
        }
        for slot in 0..FRAMES_IN_FLIGHT {
            Self::write_uniforms(p, slot, scene)?;
        }
        Ok(())
    }

    /// Renders `count` frames of `p`, frame k with the uniforms of `scene_for(k)` (which must
    /// have the objects `p` was prepared from), keeping [`FRAMES_IN_FLIGHT`] frames in flight:
    /// frame k+1 renders while frame k is read back and handed to `on_frame`, in order. Host
    /// memory holds at most one frame per slot. On an error every submitted frame is waited for
    /// before it is returned.
    pub fn render_sequence(
        &mut self,
        p: &mut Prepared,
        count: usize,
        scene_for: &mut dyn FnMut(usize) -> Result<Scene>,
        on_frame: &mut dyn FnMut(usize, Frame) -> Result<()>,
    ) -> Result<()> {
        let mut pending: [Option<(usize, Instant)>; FRAMES_IN_FLIGHT] = [None; FRAMES_IN_FLIGHT];
        let options = DrawOptions::default();
        let mut run = |r: &mut Renderer, pending: &mut [Option<(usize, Instant)>; FRAMES_IN_FLIGHT]| -> Result<()> {
            // An error from `scene_for` (an interruption, say) stops submitting; the frames
            // already submitted are still delivered before it is returned.
            let mut stopped = None;
            for k in 0..count {
                let slot = k % FRAMES_IN_FLIGHT;
                if let Some((j, started)) = pending[slot].take() {
                    let frame = r.collect_frame(p, slot, options, started)?;
                    on_frame(j, frame)?;
                }
                let scene = match scene_for(k) {
                    Ok(s) => s,
                    Err(e) => {
                        stopped = Some(e);
                        break;
                    }
                };
                if scene.objects.len() != p.sets.len() {
                    return Err(Error::Scene {
                        path: None,
                        message: format!("frame {k}: the objects differ from the prepared scene"),
                    });
                }
                Self::write_uniforms(p, slot, &scene)?;
                pending[slot] = Some((k, r.submit_frame(p, slot, options)?));
            }
            // The rest, oldest first.
            let mut rest: Vec<(usize, usize, Instant)> = pending
                .iter_mut()
                .enumerate()
                .filter_map(|(slot, job)| job.take().map(|(j, t)| (j, slot, t)))
                .collect();
            rest.sort_by_key(|r| r.0);
            for (j, slot, started) in rest {
                let frame = r.collect_frame(p, slot, options, started)?;
                on_frame(j, frame)?;
            }
            stopped.map_or(Ok(()), Err)
        };
        let result = run(self, &mut pending);
        if result.is_err() {
            for (slot, job) in pending.iter().enumerate() {
                if job.is_some() {
                    let _ = self.commands[slot].wait();
                }
            }
        }
        result
    }

    /// Writes slot `slot`'s uniform blocks from `scene`, and decides for its camera what each
    /// object's frame culls.
    fn write_uniforms(p: &mut Prepared, slot: usize, scene: &Scene) -> Result<()> {
        let aspect = scene.size.0 as f64 / scene.size.1 as f64;
        p.culls[slot].clear();
        for (k, object) in scene.objects.iter().enumerate() {
            let u = DrawUniforms::new(scene, object)?;
            p.uniforms.write(
                slot as u64 * p.slot_bytes + p.uniform_stride * k as u64,
                bytemuck::bytes_of(&u),
            )?;
            let choice = cull::choose(object, p.facts[k].as_ref(), &scene.camera, aspect, p.culling);
            p.culls[slot].push(choice);
        }
        Ok(())
    }

    /// The MSAA sample counts colour and depth attachments support together.
    pub fn supported_sample_counts(&self) -> Vec<u32> {
        let flags =
            self.device.limits.framebuffer_color_sample_counts & self.device.limits.framebuffer_depth_sample_counts;
        (0..7)
            .map(|i| 1u32 << i)
            .filter(|&n| flags.contains(vk::SampleCountFlags::from_raw(n)))
            .collect()
    }

    /// How many pipelines this renderer has created so far.
    pub fn pipelines_created(&self) -> usize {
        self.pipelines_created
    }

    /// Renders `scene` once: prepare + draw.
    pub fn render(&mut self, scene: &Scene) -> Result<Frame> {
        let prepared = self.prepare(scene)?;
        self.draw(&prepared)
    }

    fn module(&mut self, name: &'static str) -> Result<vk::ShaderModule> {
        if let Some(m) = self.modules.get(name) {
            return Ok(m.raw);
        }
        let spv = SPIRV
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, b)| *b)
            .ok_or(Error::Shader {
                name,
                message: "not embedded".into(),
            })?;
        let m = ShaderModule::new(&self.device, name, spv)?;
        let raw = m.raw;
        self.modules.insert(name, m);
        Ok(raw)
    }

    fn ensure_pipeline(&mut self, kind: PipelineKind, pass_key: PassKey) -> Result<()> {
        if self.pipelines.contains_key(&(kind, pass_key)) {
            return Ok(());
        }
        if !self.passes.contains_key(&pass_key) {
            let pass = gpu::create_render_pass(&self.device, pass_key.0, pass_key.1, pass_key.2)?;
            self.passes.insert(pass_key, pass);
        }
        let (vert, frag, layout, spec, cull) = match kind {
            PipelineKind::Mesh(MeshPipeline {
                shading,
                lights,
                cull,
                format,
            }) => {
                let (vert, frag) = format.shaders(shading.interpolation);
                let raw = (pass_key.0 == vk::Format::R32G32B32A32_SFLOAT) as i32;
                let spec = vec![
                    (1, shading.model.spec_constant()),
                    (2, raw),
                    (3, lights as i32),
                    (4, (format.normals == NormalFormat::Oct16) as i32),
                ];
                (vert, frag, format.layout(), spec, cull)
            }
            PipelineKind::Edges => ("edge.vert.spv", "edge.frag.spv", edge_layout(), Vec::new(), Cull::None),
        };
        self.module(vert)?;
        self.module(frag)?;
        let (Some(vm), Some(fm), Some(pass)) = (
            self.modules.get(vert),
            self.modules.get(frag),
            self.passes.get(&pass_key),
        ) else {
            return Err(Error::Shader {
                name: "mesh",
                message: "module missing".into(),
            });
        };
        let name = format!("pipeline {kind:?} {pass_key:?}");
        let pipeline = gpu::create_graphics_pipeline(
            &self.device,
            &GraphicsPipelineDesc {
                name: &name,
                vertex: vm,
                fragment: fm,
                spec_constants: &spec,
                layout: &layout,
                pipeline_layout: &self.layouts[kind.layout()].0,
                render_pass: pass,
                lines: kind == PipelineKind::Edges,
                cull: cull.flags(),
                samples: pass_key.1,
            },
        )?;
        self.pipelines.insert((kind, pass_key), pipeline);
        self.pipelines_created += 1;
        Ok(())
    }

    fn upload(&self, name: &str, bytes: &[u8], usage: vk::BufferUsageFlags) -> Result<Buffer> {
        let desc = BufferDesc {
            name,
            size: bytes.len() as u64,
            usage,
            memory: MemoryUse::Upload,
        };
        let mut b = Buffer::new(&self.device, &desc)?;
        b.write(0, bytes)?;
        Ok(b)
    }

    fn upload_texture(&mut self, t: &Texture) -> Result<Image> {
        let max = self.device.max_image_dimension();
        if t.width > max || t.height > max {
            return Err(Error::Image {
                path: t.name.clone().into(),
                message: format!(
                    "texture is {}x{}, larger than this device's maxImageDimension2D {max}",
                    t.width, t.height
                ),
            });
        }
        let extent = vk::Extent2D {
            width: t.width,
            height: t.height,
        };
        let image = Image::new(
            &self.device,
            &ImageDesc {
                name: &t.name,
                extent,
                format: vk::Format::R8G8B8A8_UNORM,
                usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
                aspect: vk::ImageAspectFlags::COLOR,
                samples: vk::SampleCountFlags::TYPE_1,
                host_readable: false,
            },
        )?;
        let staging = self.upload("texture staging", &t.rgba, vk::BufferUsageFlags::TRANSFER_SRC)?;
        self.commands[0].upload_image(&staging, &image, extent)?;
        Ok(image)
    }

    /// Validates `scene`, creates the pipelines it needs (once per renderer), and uploads its
    /// meshes, textures and uniforms. A mesh shared by several objects in the same vertex
    /// layout, and a texture shared by several materials, is uploaded once.
    pub fn prepare(&mut self, scene: &Scene) -> Result<Prepared> {
        self.prepare_with(scene, PrepareOptions::default())
    }

    /// [`Renderer::prepare`] with a choice of layout and culling, to measure against.
    pub fn prepare_with(&mut self, scene: &Scene, options: PrepareOptions) -> Result<Prepared> {
        scene.validate()?;
        let analysis = SceneAnalysis::of(scene, options.culling);
        let prepared = self.prepare_analysed(scene, options, &analysis)?;
        if let Some(entry) = self.stage_times.iter_mut().find(|(s, _)| *s == "adjacency") {
            entry.1 += analysis.took;
        }
        Ok(prepared)
    }

    /// [`Renderer::prepare_with`] using an analysis made beforehand (objects whose mesh differs
    /// from the one analysed are analysed again).
    pub fn prepare_analysed(
        &mut self,
        scene: &Scene,
        options: PrepareOptions,
        analysis: &SceneAnalysis,
    ) -> Result<Prepared> {
        scene.validate()?;
        let (mut pipeline_time, mut adjacency_time, mut upload_time) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
        let aspect = scene.size.0 as f64 / scene.size.1 as f64;
        let (w, h) = scene.size;
        let max = self.device.max_image_dimension();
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
        let supported =
            self.device.limits.framebuffer_color_sample_counts & self.device.limits.framebuffer_depth_sample_counts;
        if !supported.contains(samples) {
            return Err(Error::Unsupported(format!(
                "{} samples per pixel (colour and depth support {supported:?})",
                scene.samples
            )));
        }
        let host_read = options.readback == Readback::Auto
            && samples == vk::SampleCountFlags::TYPE_1
            && self.device.host_target(format);
        let pass_key: PassKey = (format, samples, host_read);
        let align = self.device.limits.min_uniform_buffer_offset_alignment.max(16);
        let block = std::mem::size_of::<DrawUniforms>() as u64;
        let stride = block.div_ceil(align) * align;
        let n = scene.objects.len();
        let textured = scene.objects.iter().filter(|o| o.shading.textured).count() as u32;

        let uniforms = Buffer::new(
            &self.device,
            &BufferDesc {
                name: "draw uniforms",
                size: stride * (n * FRAMES_IN_FLIGHT) as u64,
                usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                memory: MemoryUse::Upload,
            },
        )?;
        // Every object gets a plain set (its mesh or its silhouettes use it); textured ones a
        // textured set as well.
        let set_count = n as u32 + textured;
        let mut sizes = vec![vk::DescriptorPoolSize {
            ty: vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC,
            descriptor_count: set_count,
        }];
        if textured > 0 {
            sizes.push(vk::DescriptorPoolSize {
                ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                descriptor_count: textured,
            });
        }
        let pool = DescriptorPool::new(&self.device, set_count, &sizes, "draw descriptor pool")?;
        if textured > 0 && self.sampler.is_none() {
            self.sampler = Some(Sampler::linear_repeat(&self.device)?);
        }

        let mut uploaded = uniforms.size();
        let mut mesh_vertices = 0;
        let mut facts: Vec<Option<MeshFacts>> = Vec::with_capacity(n);
        let mut draws = Vec::new();
        let mut meshes: Vec<MeshBuffers> = Vec::new();
        let mut mesh_index: HashMap<(*const crate::mesh::Mesh, Option<VertexFormat>), usize> = HashMap::new();
        let point_lights = scene.has_point_light();
        let mut textures: Vec<Image> = Vec::new();
        let mut texture_index: HashMap<*const Texture, usize> = HashMap::new();
        let mut sets = Vec::with_capacity(n);
        for (k, object) in scene.objects.iter().enumerate() {
            let offset = stride * k as u64;
            let plain = pool.allocate(&self.device, &self.layouts[0].1)?;
            gpu::write_uniform_descriptor(&self.device, plain, 0, &uniforms, block);
            let textured_set = if object.shading.textured {
                let t = pool.allocate(&self.device, &self.layouts[1].1)?;
                gpu::write_uniform_descriptor(&self.device, t, 0, &uniforms, block);
                t
            } else {
                plain
            };
            sets.push(([plain, textured_set], offset as u32));

            let shading = object.shading;
            // What the mesh's topology allows, learnt once per mesh; the frame's camera decides
            // the rest (see `write_uniforms`). The pipeline for this camera is made now.
            let started = Instant::now();
            let fact = analysis.facts(k, object, options.culling);
            adjacency_time += started.elapsed();
            let choice = cull::choose(object, fact.as_ref(), &scene.camera, aspect, options.culling);
            facts.push(fact);
            let started = Instant::now();
            let lights = scene.lights.len() as u32;
            let format = VertexFormat::new(shading, point_lights, options.normals);
            // The draw's cull mode is the frame's (see `submit_frame`); the prepared kind has none.
            let pipeline = MeshPipeline {
                shading,
                lights,
                cull: Cull::None,
                format,
            };
            let kind = PipelineKind::Mesh(pipeline);
            self.ensure_pipeline(
                PipelineKind::Mesh(MeshPipeline {
                    cull: choice.cull,
                    ..pipeline
                }),
                pass_key,
            )?;
            pipeline_time += started.elapsed();
            let started = Instant::now();
            // Buffers are shared by meshes needing the same vertex format.
            let key = (Arc::as_ptr(&object.mesh), Some(format));
            let mesh = match mesh_index.get(&key) {
                Some(&i) => i,
                None => {
                    let packed = vertex_data(&object.mesh, format, options.flat)?;
                    mesh_vertices += packed.vertices;
                    let vertices = self.upload(
                        "vertices",
                        bytemuck::cast_slice(&packed.data),
                        vk::BufferUsageFlags::VERTEX_BUFFER,
                    )?;
                    uploaded += vertices.size();
                    let (count, indices) = match packed.indices {
                        Some(ix) => {
                            let b =
                                self.upload("indices", bytemuck::cast_slice(&ix), vk::BufferUsageFlags::INDEX_BUFFER)?;
                            uploaded += b.size();
                            (ix.len() as u32, Some(b))
                        }
                        None => (packed.vertices as u32, None),
                    };
                    meshes.push(MeshBuffers {
                        vertices,
                        indices,
                        count,
                    });
                    mesh_index.insert(key, meshes.len() - 1);
                    meshes.len() - 1
                }
            };
            upload_time += started.elapsed();
            draws.push(DrawItem {
                kind,
                object: k,
                mesh,
                line_width: None,
            });

            if shading.textured {
                let t = object.material.texture.as_ref().ok_or_else(|| Error::Scene {
                    path: None,
                    message: format!("object {}: textured shading without a texture", k + 1),
                })?;
                let ti = match texture_index.get(&Arc::as_ptr(t)) {
                    Some(&i) => i,
                    None => {
                        let started = Instant::now();
                        textures.push(self.upload_texture(t)?);
                        upload_time += started.elapsed();
                        uploaded += t.rgba.len() as u64;
                        texture_index.insert(Arc::as_ptr(t), textures.len() - 1);
                        textures.len() - 1
                    }
                };
                if let Some(sampler) = &self.sampler {
                    gpu::write_texture_descriptor(&self.device, textured_set, 1, &textures[ti], sampler);
                }
            }
        }
        // Silhouettes go last, over every surface.
        for (k, object) in scene.objects.iter().enumerate() {
            let Some(style) = object.silhouettes else { continue };
            let widest = self.device.max_line_width();
            if style.width > widest {
                return Err(Error::limit(
                    "silhouette width",
                    style.width,
                    format!("at most {widest} px on this device (wideLines / lineWidthRange)"),
                ));
            }
            let started = Instant::now();
            self.ensure_pipeline(PipelineKind::Edges, pass_key)?;
            pipeline_time += started.elapsed();
            let key = (Arc::as_ptr(&object.mesh), None);
            let mesh = match mesh_index.get(&key) {
                Some(&i) => i,
                None => {
                    let started = Instant::now();
                    let data = edge_data(&object.mesh);
                    adjacency_time += started.elapsed();
                    if data.is_empty() {
                        continue;
                    }
                    let vertices = self.upload(
                        "edges",
                        bytemuck::cast_slice(&data),
                        vk::BufferUsageFlags::VERTEX_BUFFER,
                    )?;
                    uploaded += vertices.size();
                    meshes.push(MeshBuffers {
                        vertices,
                        indices: None,
                        count: (data.len() / 12) as u32,
                    });
                    mesh_index.insert(key, meshes.len() - 1);
                    meshes.len() - 1
                }
            };
            draws.push(DrawItem {
                kind: PipelineKind::Edges,
                object: k,
                mesh,
                line_width: Some(style.width),
            });
        }
        let bg = scene.background;
        let mut prepared = Prepared {
            draws,
            facts,
            culls: std::array::from_fn(|_| Vec::new()),
            culling: options.culling,
            mesh_vertices,
            meshes,
            sets,
            uniforms,
            uniform_stride: stride,
            slot_bytes: stride * n as u64,
            _textures: textures,
            _pool: pool,
            extent: vk::Extent2D { width: w, height: h },
            pass: pass_key,
            clear: [bg[0], bg[1], bg[2], 1.0],
            triangles: scene.triangle_count(),
            uploaded_bytes: uploaded,
        };
        let started = Instant::now();
        for slot in 0..FRAMES_IN_FLIGHT {
            Self::write_uniforms(&mut prepared, slot, scene)?;
        }
        upload_time += started.elapsed();
        self.record_stage("pipelines", pipeline_time);
        self.record_stage("adjacency", adjacency_time);
        self.record_stage("upload", upload_time);
        Ok(prepared)
    }

    /// Slot `slot`'s target for `extent` and `pass_key`, if it has one.
    fn target(&self, slot: usize, extent: vk::Extent2D, pass_key: PassKey) -> Option<&Target> {
        self.targets[slot]
            .iter()
            .find(|t| t.extent == extent && t.pass == pass_key)
    }

    /// Makes sure slot `slot` (idle) has a target for `extent` and `pass_key`.
    fn ensure_target(&mut self, slot: usize, extent: vk::Extent2D, pass_key: PassKey) -> Result<()> {
        if self.target(slot, extent, pass_key).is_some() {
            return Ok(());
        }
        if self.targets[slot].len() >= 2 {
            self.targets[slot].remove(0);
        }
        let (format, samples, host_read) = pass_key;
        let single = samples == vk::SampleCountFlags::TYPE_1;
        let image = |name, format, usage, aspect, samples, host_readable| {
            Image::new(
                &self.device,
                &ImageDesc {
                    name,
                    extent,
                    format,
                    usage,
                    aspect,
                    samples,
                    host_readable,
                },
            )
        };
        let colour_usage = vk::ImageUsageFlags::COLOR_ATTACHMENT;
        let readable = vk::ImageUsageFlags::TRANSFER_SRC;
        // Multisampled attachments live only inside the pass.
        let (colour_extra, depth_extra) = if single {
            (readable, readable)
        } else {
            (
                vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
                vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
            )
        };
        let color = image(
            "colour attachment",
            format,
            colour_usage | colour_extra,
            vk::ImageAspectFlags::COLOR,
            samples,
            host_read,
        )?;
        let depth = image(
            "depth attachment",
            gpu::DEPTH_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | depth_extra,
            vk::ImageAspectFlags::DEPTH,
            samples,
            false,
        )?;
        let resolve = if single {
            None
        } else {
            Some(image(
                "resolve attachment",
                format,
                colour_usage | readable,
                vk::ImageAspectFlags::COLOR,
                vk::SampleCountFlags::TYPE_1,
                false,
            )?)
        };
        let pass = self
            .passes
            .get(&pass_key)
            .ok_or(Error::Unsupported(format!("render pass for {pass_key:?}")))?;
        let framebuffer = Framebuffer::new(&self.device, pass, &color, &depth, resolve.as_ref(), extent)?;
        let readback = if host_read {
            None
        } else {
            Some(Buffer::new(
                &self.device,
                &BufferDesc {
                    name: "readback",
                    size: extent.width as u64 * extent.height as u64 * bytes_per_pixel(format),
                    usage: vk::BufferUsageFlags::TRANSFER_DST,
                    memory: MemoryUse::Readback,
                },
            )?)
        };
        self.targets[slot].push(Target {
            extent,
            pass: pass_key,
            framebuffer,
            color,
            resolve,
            depth,
            readback,
            depth_readback: None,
        });
        Ok(())
    }

    /// Draws a prepared scene and reads the image back.
    pub fn draw(&mut self, p: &Prepared) -> Result<Frame> {
        self.draw_with(p, DrawOptions::default())
    }

    /// Draws a prepared scene and reads back what `options` ask for.
    pub fn draw_with(&mut self, p: &Prepared, options: DrawOptions) -> Result<Frame> {
        let started = self.submit_frame(p, 0, options)?;
        let frame = self.collect_frame(p, 0, options, started)?;
        self.record_stage("frame on the device", frame.gpu_wall);
        self.record_stage("readback", started.elapsed().saturating_sub(frame.gpu_wall));
        Ok(frame)
    }

    /// Records and submits a frame of `p` in frame-in-flight `slot` (its attachments, command
    /// buffer and uniform blocks), without waiting. The slot must be idle.
    fn submit_frame(&mut self, p: &Prepared, slot: usize, options: DrawOptions) -> Result<Instant> {
        self.ensure_target(slot, p.extent, p.pass)?;
        if options.coverage && p.pass.1 != vk::SampleCountFlags::TYPE_1 {
            return Err(Error::Unsupported("coverage readback of a multisampled frame".into()));
        }
        if options.coverage {
            let (extent, pass) = (p.extent, p.pass);
            let slot_targets = &mut self.targets[slot];
            if let Some(t) = slot_targets
                .iter_mut()
                .find(|t| t.extent == extent && t.pass == pass && t.depth_readback.is_none())
            {
                let desc = BufferDesc {
                    name: "depth readback",
                    size: t.extent.width as u64 * t.extent.height as u64 * 4,
                    usage: vk::BufferUsageFlags::TRANSFER_DST,
                    memory: MemoryUse::Readback,
                };
                t.depth_readback = Some(Buffer::new(&self.device, &desc)?);
            }
        }
        // This frame's cull decisions pick the mesh pipelines; one not needed before (the
        // camera moved inside a mesh, say) is created now.
        let kind_of = |d: &DrawItem| match d.kind {
            PipelineKind::Mesh(m) => PipelineKind::Mesh(MeshPipeline {
                cull: p.culls[slot][d.object].cull,
                ..m
            }),
            k => k,
        };
        for d in &p.draws {
            self.ensure_pipeline(kind_of(d), p.pass)?;
        }
        let t = self.targets[slot]
            .iter()
            .find(|t| t.extent == p.extent && t.pass == p.pass);
        let (Some(t), Some(pass)) = (t, self.passes.get(&p.pass)) else {
            return Err(Error::Unsupported("render target".into()));
        };
        let mut draws = Vec::with_capacity(p.draws.len());
        for d in p.draws.iter().filter(|_| !options.clear_only) {
            let pipeline = self
                .pipelines
                .get(&(kind_of(d), p.pass))
                .ok_or(Error::Unsupported("a scene prepared by another renderer".into()))?;
            let (sets, uniform_offset) = p.sets[d.object];
            let m = &p.meshes[d.mesh];
            draws.push(RecordedDraw {
                pipeline,
                layout: &self.layouts[d.kind.layout()].0,
                set: sets[d.kind.layout()],
                uniform_offset: uniform_offset + (slot as u64 * p.slot_bytes) as u32,
                vertices: &m.vertices,
                indices: m.indices.as_ref(),
                count: m.count,
                line_width: d.line_width,
            });
        }
        self.commands[slot].record_frame(&FrameRecording {
            render_pass: pass,
            framebuffer: &t.framebuffer,
            extent: p.extent,
            clear: p.clear,
            color: t.resolve.as_ref().unwrap_or(&t.color),
            readback: t.readback.as_ref(),
            depth: if options.coverage {
                t.depth_readback.as_ref().map(|b| (&t.depth, b))
            } else {
                None
            },
            draws,
        })?;
        let started = Instant::now();
        self.commands[slot].submit()?;
        Ok(started)
    }

    /// Waits for the frame in `slot` (submitted at `started`) and reads it back.
    fn collect_frame(&mut self, p: &Prepared, slot: usize, options: DrawOptions, started: Instant) -> Result<Frame> {
        self.commands[slot].wait()?;
        let gpu_wall = started.elapsed();
        let gpu_time = self.commands[slot].frame_gpu_time()?;
        let Some(t) = self.target(slot, p.extent, p.pass) else {
            return Err(Error::Unsupported("render target".into()));
        };
        let covered = match (&t.depth_readback, options.coverage) {
            (Some(b), true) => Some(
                b.bytes()
                    .chunks_exact(4)
                    .map(|d| f32::from_ne_bytes([d[0], d[1], d[2], d[3]]) > 0.0)
                    .collect(),
            ),
            _ => None,
        };
        // The pixels, from the readback buffer or, read in place, from the colour image.
        let bytes: Vec<u8> = match &t.readback {
            Some(b) => b.bytes().to_vec(),
            None => t
                .color
                .read_pixels(bytes_per_pixel(p.pass.0) as usize)
                .ok_or(Error::Unsupported(
                    "an in-place readback of an image the host cannot see".into(),
                ))?,
        };
        let (rgba, float) = if p.pass.0 == vk::Format::R32G32B32A32_SFLOAT {
            let raw: Vec<[f32; 4]> = bytes
                .chunks_exact(16)
                .map(|px| {
                    std::array::from_fn(|c| {
                        f32::from_ne_bytes([px[4 * c], px[4 * c + 1], px[4 * c + 2], px[4 * c + 3]])
                    })
                })
                .collect();
            let rgba = raw
                .iter()
                .flat_map(|p| p.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8))
                .collect();
            (rgba, Some(raw))
        } else {
            (bytes, None)
        };
        Ok(Frame {
            width: p.extent.width,
            height: p.extent.height,
            rgba,
            gpu_wall,
            gpu_time,
            covered,
            float,
        })
    }
}

/// The colour attachment's format for `scene`.
fn output_format(scene: &Scene) -> vk::Format {
    if scene.float_output {
        vk::Format::R32G32B32A32_SFLOAT
    } else if scene.srgb {
        vk::Format::R8G8B8A8_SRGB
    } else {
        vk::Format::R8G8B8A8_UNORM
    }
}

/// The Vulkan flag for `n` samples per pixel, if `n` is a power of two up to 64.
fn sample_flags(n: u32) -> Option<vk::SampleCountFlags> {
    (n.is_power_of_two() && n <= 64).then(|| vk::SampleCountFlags::from_raw(n))
}

/// Bytes per texel of the colour formats the renderer reads back.
fn bytes_per_pixel(format: vk::Format) -> u64 {
    if format == vk::Format::R32G32B32A32_SFLOAT {
        16
    } else {
        4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_vertex_format_names_shaders_that_build_rs_compiled() {
        use crate::shading::Interpolation;
        for interpolation in [Interpolation::Face, Interpolation::Vertex, Interpolation::Pixel] {
            let face = interpolation == Interpolation::Face;
            for face_point in [false, face] {
                for textured in [false, true] {
                    for normals in [NormalFormat::F32, NormalFormat::Oct16] {
                        let f = VertexFormat {
                            face,
                            face_point,
                            textured,
                            normals,
                        };
                        let (vert, frag) = f.shaders(interpolation);
                        for name in [vert, frag] {
                            assert!(SPIRV.iter().any(|(n, _)| *n == name), "{f:?}: {name} not compiled");
                        }
                    }
                }
            }
        }
    }
}
