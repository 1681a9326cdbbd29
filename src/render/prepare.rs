//! Preparing a scene: validate it, apply its error budget, plan it ([`super::plan`]), then
//! create exactly what the plan lists — pipelines, buffers, textures, descriptor sets — with
//! every copy to device-local memory in one staging buffer and one submission. What
//! [`Prepared`] owns.

use std::time::Instant;

use ash::vk;

use super::cull::MeshFacts;
use super::plan::{self, DrawItem, Plan, PrepareOptions};
use super::program::{DrawUniforms, PassKey};
use super::{CullChoice, Renderer, SceneAnalysis, FRAMES_IN_FLIGHT};
use crate::scene::Scene;
use crate::vk::{self as gpu, Buffer, BufferDesc, DescriptorPool, Image, ImageDesc, MemoryUse};
use crate::{Error, Result};

/// The GPU copy of one mesh in one vertex layout.
pub(super) struct MeshBuffers {
    pub(super) vertices: Buffer,
    pub(super) indices: Option<Buffer>,
    pub(super) count: u32,
}

/// A scene uploaded to the GPU, ready to be drawn any number of times.
pub struct Prepared {
    pub(super) draws: Vec<DrawItem>,
    /// Per object: what its mesh's closure and bounds allow (`None`: never culled).
    pub(super) facts: Vec<Option<MeshFacts>>,
    /// Per frame-in-flight slot, per object: the faces its frame culls, and why.
    pub(super) culls: [Vec<CullChoice>; FRAMES_IN_FLIGHT],
    /// Per frame-in-flight slot: whether its frame's camera is orthographic.
    pub(super) orthographic: [bool; FRAMES_IN_FLIGHT],
    /// Vertices uploaded for mesh draws (not silhouettes).
    pub(super) mesh_vertices: usize,
    pub(super) meshes: Vec<MeshBuffers>,
    /// Per object: per frame-in-flight slot, its descriptor set for each pipeline layout it
    /// is drawn with (see `PipelineKind::layout`); and its dynamic uniform offset.
    pub(super) sets: Vec<([[vk::DescriptorSet; 2]; FRAMES_IN_FLIGHT], u32)>,
    /// Per frame-in-flight slot, the uniform blocks its frames read through the sets: one
    /// buffer a slot, so writing one slot's never waits for the other slot's frame.
    pub(super) uniforms: [Buffer; FRAMES_IN_FLIGHT],
    /// Bytes between consecutive objects' uniform blocks.
    pub(super) uniform_stride: u64,
    pub(super) _textures: Vec<Image>,
    // Frees the sets.
    pub(super) _pool: DescriptorPool,
    pub(super) extent: vk::Extent2D,
    pub(super) pass: PassKey,
    pub(super) clear: [f32; 4],
    pub(super) triangles: usize,
    pub(super) uploaded_bytes: u64,
    /// Whether its meshes went to device-local memory through a staging buffer.
    pub(super) staged: bool,
}

impl Drop for Prepared {
    fn drop(&mut self) {
        // Every frame of this scene reads a uniform buffer: once they are idle, nothing
        // pending uses its descriptor sets, textures or meshes either.
        for u in &self.uniforms {
            let _ = u.wait_idle();
        }
    }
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

    /// Whether its meshes were copied into device-local memory through a staging buffer (on a
    /// device whose memory the host cannot map at full size, or as asked), rather than
    /// written in place.
    pub fn staged(&self) -> bool {
        self.staged
    }

    /// Whether its frames are read from the colour image in place (see [`Readback`]).
    pub fn reads_in_place(&self) -> bool {
        self.pass.host_read
    }

    /// Per object: what the last frame written culled, and why.
    pub fn culling(&self) -> &[CullChoice] {
        &self.culls[0]
    }
}

impl Renderer {
    /// Validates `scene`, applies its error budget, and plans it: everything preparing it will
    /// create on this device (see [`Plan`]). CPU work, but for the budget's thumbnails of
    /// OBJ meshes, which it draws on this device.
    pub fn plan(&mut self, scene: &Scene, options: PrepareOptions) -> Result<Plan> {
        self.plan_analysed(scene, options, None)
    }

    /// [`Renderer::plan`] using an analysis made beforehand, on a second thread while the
    /// renderer was created, say (objects whose mesh differs from the one analysed, the
    /// budget's among them, are analysed again).
    pub fn plan_analysed(
        &mut self,
        scene: &Scene,
        options: PrepareOptions,
        analysis: Option<&SceneAnalysis>,
    ) -> Result<Plan> {
        scene.validate()?;
        let mut scene = scene.clone();
        let budget = super::calibrate::apply_budget(self, &mut scene, options.budget)?;
        let started = Instant::now();
        let own;
        let analysis = match analysis {
            Some(a) => a,
            None => {
                own = SceneAnalysis::of(&scene);
                &own
            }
        };
        let plan = plan::build(scene, budget, &self.device, options, analysis)?;
        self.record_stage("plan", started.elapsed());
        Ok(plan)
    }

    /// Validates `scene`, creates the pipelines it needs (once per renderer), and uploads its
    /// meshes, textures and uniforms. A mesh shared by several objects in the same vertex
    /// layout, and a texture shared by several materials, is uploaded once. The scene's
    /// `max_error`, if any, is followed.
    pub fn prepare(&mut self, scene: &Scene) -> Result<Prepared> {
        self.prepare_with(scene, PrepareOptions::default())
    }

    /// [`Renderer::prepare`] with a choice of readback, normal storage, output passes and
    /// budget.
    pub fn prepare_with(&mut self, scene: &Scene, options: PrepareOptions) -> Result<Prepared> {
        let plan = self.plan(scene, options)?;
        self.prepare_plan(&plan)
    }

    /// Creates what `plan` lists and nothing else (pipelines, samplers and the render pass
    /// only where this renderer has not built them yet), and writes the first frame's
    /// uniforms.
    pub fn prepare_plan(&mut self, plan: &Plan) -> Result<Prepared> {
        let started = Instant::now();
        self.cache.ensure_pass(plan.pass)?;
        for p in &plan.pipelines {
            self.cache.ensure_pipeline(p.key.0, p.key.1)?;
        }
        let pipeline_time = started.elapsed();
        let started = Instant::now();
        let n = plan.scene.objects.len();
        let uniform_buffer = |slot: usize| {
            Buffer::new(
                &self.device,
                &BufferDesc {
                    name: if slot == 0 {
                        "draw uniforms 0"
                    } else {
                        "draw uniforms 1"
                    },
                    size: plan.uniform_stride * n as u64,
                    usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                    memory: MemoryUse::Upload,
                },
            )
        };
        let uniforms: [Buffer; FRAMES_IN_FLIGHT] = [uniform_buffer(0)?, uniform_buffer(1)?];
        let (meshes, textures, texels) = self.upload(plan)?;
        let pool = self.descriptor_pool(plan)?;
        let mut sets = Vec::with_capacity(n);
        for (k, texture) in plan.object_textures.iter().enumerate() {
            let mut slots = [[vk::DescriptorSet::null(); 2]; FRAMES_IN_FLIGHT];
            for (slot, u) in uniforms.iter().enumerate() {
                slots[slot] = self.object_sets(&pool, u, texture.map(|t| (&textures[t], &plan.textures[t].sampler)))?;
            }
            sets.push((slots, (plan.uniform_stride * k as u64) as u32));
        }
        // What was created, counted apart from the plan's figures so that a test can compare
        // the two: the buffers' sizes and the texels copied.
        let buffers = (uniforms.iter()).chain(
            meshes
                .iter()
                .flat_map(|m| std::iter::once(&m.vertices).chain(&m.indices)),
        );
        let uploaded_bytes = buffers.map(Buffer::size).sum::<u64>() + texels;
        let bg = plan.scene.background;
        let (w, h) = plan.scene.size;
        let mut prepared = Prepared {
            draws: plan.draws.clone(),
            facts: plan.facts.clone(),
            culls: std::array::from_fn(|_| Vec::new()),
            orthographic: [false; FRAMES_IN_FLIGHT],
            mesh_vertices: plan.meshes.iter().map(|m| m.mesh_vertices).sum(),
            meshes,
            sets,
            uniforms,
            uniform_stride: plan.uniform_stride,
            _textures: textures,
            _pool: pool,
            extent: vk::Extent2D { width: w, height: h },
            pass: plan.pass,
            clear: [bg[0], bg[1], bg[2], 1.0],
            triangles: plan.scene.triangle_count(),
            uploaded_bytes,
            staged: plan.staged,
        };
        for slot in 0..FRAMES_IN_FLIGHT {
            Self::write_uniforms(&mut prepared, slot, &plan.scene)?;
        }
        self.record_stage("pipelines", pipeline_time);
        self.record_stage("upload", started.elapsed());
        Ok(prepared)
    }

    /// The plan's meshes and textures on the GPU: written in place where the plan maps them,
    /// else copied from one staging buffer in one submission.
    /// Gives the mesh buffers, the textures and the bytes of texels copied into them.
    fn upload(&mut self, plan: &Plan) -> Result<(Vec<MeshBuffers>, Vec<Image>, u64)> {
        let staging: u64 = (plan.uploads.iter())
            .filter(|r| r.kind == plan::Kind::Buffer(plan::Memory::Staging))
            .map(|r| r.bytes)
            .sum();
        let mut belt = Belt {
            buffer: (staging > 0)
                .then(|| {
                    let desc = BufferDesc {
                        name: "staging",
                        size: staging,
                        usage: vk::BufferUsageFlags::TRANSFER_SRC,
                        memory: MemoryUse::Upload,
                    };
                    Buffer::new(&self.device, &desc)
                })
                .transpose()?,
            next: 0,
        };
        if belt.buffer.is_some() {
            self.uploads.begin_uploads()?;
        }
        let mut meshes = Vec::with_capacity(plan.meshes.len());
        for m in &plan.meshes {
            let vertex = vk::BufferUsageFlags::VERTEX_BUFFER;
            let name = if m.indices.is_some() { "vertices" } else { "edges" };
            let vertices = self.static_buffer(&mut belt, name, &m.vertices, vertex, plan.staged)?;
            let indices = match &m.indices {
                Some(i) => Some(self.static_buffer(
                    &mut belt,
                    "indices",
                    bytemuck::cast_slice(i),
                    vk::BufferUsageFlags::INDEX_BUFFER,
                    plan.staged,
                )?),
                None => None,
            };
            meshes.push(MeshBuffers {
                vertices,
                indices,
                count: m.count,
            });
        }
        let (mut textures, mut texels) = (Vec::with_capacity(plan.textures.len()), 0);
        for t in &plan.textures {
            let texture = &t.texture;
            let image = Image::new(
                &self.device,
                &ImageDesc {
                    name: &texture.name,
                    extent: t.levels[0].1,
                    format: if texture.srgb {
                        vk::Format::R8G8B8A8_SRGB
                    } else {
                        vk::Format::R8G8B8A8_UNORM
                    },
                    usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
                    aspect: vk::ImageAspectFlags::COLOR,
                    samples: vk::SampleCountFlags::TYPE_1,
                    host_readable: false,
                    mip_levels: t.levels.len() as u32,
                },
            )?;
            let (staging, offset) = belt.put(&t.bytes)?;
            texels += t.bytes.len() as u64;
            let levels: Vec<_> = t.levels.iter().map(|&(o, e)| (offset + o, e)).collect();
            self.uploads.copy_image(staging, &image, &levels)?;
            textures.push(image);
        }
        if belt.buffer.is_some() {
            self.uploads.finish_uploads()?;
        }
        Ok((meshes, textures, texels))
    }

    /// A static buffer of `bytes` the GPU alone reads: written in place, or when `staged`
    /// created device-local and filled from `belt` by a recorded copy.
    fn static_buffer(
        &mut self,
        belt: &mut Belt,
        name: &str,
        bytes: &[u8],
        usage: vk::BufferUsageFlags,
        staged: bool,
    ) -> Result<Buffer> {
        let mut desc = BufferDesc {
            name,
            size: bytes.len() as u64,
            usage,
            memory: MemoryUse::Upload,
        };
        if !staged {
            let mut b = Buffer::new(&self.device, &desc)?;
            b.write(0, bytes)?;
            return Ok(b);
        }
        desc.usage |= vk::BufferUsageFlags::TRANSFER_DST;
        desc.memory = MemoryUse::Device;
        let dst = Buffer::new(&self.device, &desc)?;
        let (staging, offset) = belt.put(bytes)?;
        self.uploads.copy_buffer(staging, offset, &dst)?;
        Ok(dst)
    }

    /// A pool with, per frame-in-flight slot, the plan's sets: a plain set per object (its
    /// mesh or its silhouettes use it) and a textured set per textured object.
    fn descriptor_pool(&mut self, plan: &Plan) -> Result<DescriptorPool> {
        let set_count = plan.descriptor_sets() as u32;
        let textured = (FRAMES_IN_FLIGHT * plan.object_textures.iter().flatten().count()) as u32;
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
        DescriptorPool::new(&self.device, set_count, &sizes, "draw descriptor pool")
    }

    /// An object's descriptor sets for the plain and the textured pipeline layout (the same set
    /// twice when it has no `texture`), their bindings written.
    fn object_sets(
        &mut self,
        pool: &DescriptorPool,
        uniforms: &Buffer,
        texture: Option<(&Image, &gpu::SamplerDesc)>,
    ) -> Result<[vk::DescriptorSet; 2]> {
        let block = std::mem::size_of::<DrawUniforms>() as u64;
        let plain = pool.allocate(&self.device, self.cache.set_layout(0))?;
        gpu::write_uniform_descriptor(&self.device, plain, 0, uniforms, block);
        let Some((image, desc)) = texture else {
            return Ok([plain, plain]);
        };
        let textured = pool.allocate(&self.device, self.cache.set_layout(1))?;
        gpu::write_uniform_descriptor(&self.device, textured, 0, uniforms, block);
        let sampler = self.cache.sampler(desc)?;
        gpu::write_texture_descriptor(&self.device, textured, 1, image, sampler);
        Ok([plain, textured])
    }
}

/// The staging buffer of one prepare, filled front to back.
struct Belt {
    buffer: Option<Buffer>,
    next: u64,
}

impl Belt {
    /// Writes `bytes` at the next free offset; the buffer and that offset.
    fn put(&mut self, bytes: &[u8]) -> Result<(&Buffer, u64)> {
        let Some(buffer) = self.buffer.as_mut() else {
            return Err(Error::Internal(
                "a staged upload the plan has no staging buffer for".into(),
            ));
        };
        let offset = self.next;
        buffer.write(offset, bytes)?;
        self.next += plan::staging_span(bytes.len() as u64);
        Ok((buffer, offset))
    }
}
