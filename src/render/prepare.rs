//! Preparing a scene: validate it, create the pipelines it needs, upload its meshes (each
//! mesh once per vertex format), textures and uniforms — what [`Prepared`] owns.

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;

use super::cull::{self, MeshFacts};
use super::pack::{edge_data, vertex_data};
use super::program::{
    output_format, sample_flags, uniform_stride, DrawUniforms, MeshPipeline, PassKey, PipelineKind, VertexFormat,
};
use super::{Cull, CullChoice, NormalFormat, Readback, Renderer, SceneAnalysis, FRAMES_IN_FLIGHT};
use crate::scene::{Object, Scene, Texture};
use crate::vk::{self as gpu, Buffer, BufferDesc, DescriptorPool, Image, ImageDesc, MemoryUse, Sampler};
use crate::{Error, Result};

/// One draw of a prepared scene: which pipeline, which buffers.
pub(super) struct DrawItem {
    pub(super) kind: PipelineKind,
    pub(super) object: usize,
    pub(super) mesh: usize,
    pub(super) line_width: Option<f32>,
}

/// The GPU copy of one mesh in one vertex layout.
pub(super) struct MeshBuffers {
    pub(super) vertices: Buffer,
    pub(super) indices: Option<Buffer>,
    pub(super) count: u32,
}

/// How [`Renderer::prepare_with`] lays a scene out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PrepareOptions {
    /// How the frame reaches the host.
    pub readback: Readback,
    /// How normals are stored.
    pub normals: NormalFormat,
    /// Upload meshes to device-local memory through a staging buffer even where the host can
    /// write that memory in place: the path a discrete GPU takes, on any device.
    pub staged: bool,
}

/// A scene uploaded to the GPU, ready to be drawn any number of times.
pub struct Prepared {
    pub(super) draws: Vec<DrawItem>,
    /// Per object: what its mesh's closure and bounds allow (`None`: never culled).
    pub(super) facts: Vec<Option<MeshFacts>>,
    /// Per frame-in-flight slot, per object: the faces its frame culls, and why.
    pub(super) culls: [Vec<CullChoice>; FRAMES_IN_FLIGHT],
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
    /// A static buffer of `bytes` the GPU alone reads: written in place where the host maps
    /// device memory (unless `staged`), else copied into device-local memory through a
    /// staging buffer.
    fn upload_static(&mut self, name: &str, bytes: &[u8], usage: vk::BufferUsageFlags, staged: bool) -> Result<Buffer> {
        if self.device.mappable_device_memory && !staged {
            return self.upload(name, bytes, usage);
        }
        let staging = self.upload("mesh staging", bytes, vk::BufferUsageFlags::TRANSFER_SRC)?;
        let dst = Buffer::new(
            &self.device,
            &BufferDesc {
                name,
                size: bytes.len() as u64,
                usage: usage | vk::BufferUsageFlags::TRANSFER_DST,
                memory: MemoryUse::Device,
            },
        )?;
        self.commands[0].upload_buffer(&staging, &dst)?;
        Ok(dst)
    }

    pub(super) fn upload(&self, name: &str, bytes: &[u8], usage: vk::BufferUsageFlags) -> Result<Buffer> {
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

    pub(super) fn upload_texture(&mut self, t: &Texture) -> Result<Image> {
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
        let chain = match t.sampling.mipmaps {
            Some(_) => t.mip_chain(),
            None => Vec::new(),
        };
        let image = Image::new(
            &self.device,
            &ImageDesc {
                name: &t.name,
                extent,
                format: if t.srgb {
                    vk::Format::R8G8B8A8_SRGB
                } else {
                    vk::Format::R8G8B8A8_UNORM
                },
                usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
                aspect: vk::ImageAspectFlags::COLOR,
                samples: vk::SampleCountFlags::TYPE_1,
                host_readable: false,
                mip_levels: 1 + chain.len() as u32,
            },
        )?;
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
        let staging = self.upload("texture staging", &bytes, vk::BufferUsageFlags::TRANSFER_SRC)?;
        self.commands[0].upload_image(&staging, &image, &levels)?;
        Ok(image)
    }

    /// Validates `scene`, creates the pipelines it needs (once per renderer), and uploads its
    /// meshes, textures and uniforms. A mesh shared by several objects in the same vertex
    /// layout, and a texture shared by several materials, is uploaded once.
    pub fn prepare(&mut self, scene: &Scene) -> Result<Prepared> {
        self.prepare_with(scene, PrepareOptions::default())
    }

    /// [`Renderer::prepare`] with a choice of readback and normal storage.
    pub fn prepare_with(&mut self, scene: &Scene, options: PrepareOptions) -> Result<Prepared> {
        scene.validate()?;
        let analysis = SceneAnalysis::of(scene);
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
        let pass_key = self.pass_for(scene, options.readback)?;
        let stride = uniform_stride(self.device.limits.min_uniform_buffer_offset_alignment);
        let n = scene.objects.len();
        let uniform_buffer = || {
            Buffer::new(
                &self.device,
                &BufferDesc {
                    name: "draw uniforms",
                    size: stride * n as u64,
                    usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                    memory: MemoryUse::Upload,
                },
            )
        };
        let uniforms: [Buffer; FRAMES_IN_FLIGHT] = [uniform_buffer()?, uniform_buffer()?];
        let pool = self.descriptor_pool(scene)?;
        let mut b = Builder {
            uploaded: stride * (n * FRAMES_IN_FLIGHT) as u64,
            ..Builder::default()
        };
        for (k, object) in scene.objects.iter().enumerate() {
            let sets = [
                self.object_sets(&pool, &uniforms[0], object)?,
                self.object_sets(&pool, &uniforms[1], object)?,
            ];
            b.sets.push((sets, (stride * k as u64) as u32));
            self.prepare_mesh(&mut b, scene, k, options, analysis, pass_key)?;
            if object.shading.textured {
                self.prepare_texture(&mut b, k, object, [sets[0][1], sets[1][1]])?;
            }
        }
        // Silhouettes go last, over every surface.
        for (k, object) in scene.objects.iter().enumerate() {
            if let Some(style) = object.silhouettes {
                self.prepare_edges(&mut b, k, object, style.width, (pass_key, options.staged, analysis))?;
            }
        }
        let bg = scene.background;
        let (w, h) = scene.size;
        let mut prepared = Prepared {
            draws: b.draws,
            facts: b.facts,
            culls: std::array::from_fn(|_| Vec::new()),
            mesh_vertices: b.mesh_vertices,
            meshes: b.meshes,
            sets: b.sets,
            uniforms,
            uniform_stride: stride,
            _textures: b.textures,
            _pool: pool,
            extent: vk::Extent2D { width: w, height: h },
            pass: pass_key,
            clear: [bg[0], bg[1], bg[2], 1.0],
            triangles: scene.triangle_count(),
            uploaded_bytes: b.uploaded,
            staged: options.staged || !self.device.mappable_device_memory,
        };
        let started = Instant::now();
        for slot in 0..FRAMES_IN_FLIGHT {
            Self::write_uniforms(&mut prepared, slot, scene)?;
        }
        b.upload_time += started.elapsed();
        self.record_stage("pipelines", b.pipeline_time);
        self.record_stage("adjacency", b.adjacency_time);
        self.record_stage("upload", b.upload_time);
        Ok(prepared)
    }

    /// The render pass `scene` draws into, after checking its size and sample count against
    /// this device.
    fn pass_for(&self, scene: &Scene, readback: Readback) -> Result<PassKey> {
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
        if scene.shades_per_sample() && !self.device.sample_rate_shading() {
            return Err(Error::Unsupported(
                "sample shading (the device lacks the sampleRateShading feature)".into(),
            ));
        }
        let host_read =
            readback == Readback::Auto && samples == vk::SampleCountFlags::TYPE_1 && self.device.host_target(format);
        Ok(PassKey {
            format,
            samples,
            host_read,
            outputs: Default::default(),
        })
    }

    /// A pool with, per frame-in-flight slot, a plain set per object (its mesh or its
    /// silhouettes use it) and a textured set per textured object.
    fn descriptor_pool(&mut self, scene: &Scene) -> Result<DescriptorPool> {
        let slots = FRAMES_IN_FLIGHT as u32;
        let textured = slots * scene.objects.iter().filter(|o| o.shading.textured).count() as u32;
        let set_count = slots * scene.objects.len() as u32 + textured;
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

    /// `object`'s descriptor sets for the plain and the textured pipeline layout (the same set
    /// twice when it is not textured), their uniform binding written.
    fn object_sets(&self, pool: &DescriptorPool, uniforms: &Buffer, object: &Object) -> Result<[vk::DescriptorSet; 2]> {
        let block = std::mem::size_of::<DrawUniforms>() as u64;
        let plain = pool.allocate(&self.device, &self.layouts[0].1)?;
        gpu::write_uniform_descriptor(&self.device, plain, 0, uniforms, block);
        if !object.shading.textured {
            return Ok([plain, plain]);
        }
        let textured = pool.allocate(&self.device, &self.layouts[1].1)?;
        gpu::write_uniform_descriptor(&self.device, textured, 0, uniforms, block);
        Ok([plain, textured])
    }

    /// Object `k`'s surface: what its mesh's topology allows (learnt once per mesh; the
    /// frame's camera decides the rest, see `write_uniforms`), the pipeline for this camera,
    /// and its vertex buffers, shared with every object of the same mesh and vertex format.
    fn prepare_mesh(
        &mut self,
        b: &mut Builder,
        scene: &Scene,
        k: usize,
        options: PrepareOptions,
        analysis: &SceneAnalysis,
        pass_key: PassKey,
    ) -> Result<()> {
        let object = &scene.objects[k];
        let aspect = scene.aspect();
        let started = Instant::now();
        let fact = analysis.facts(k, object);
        b.adjacency_time += started.elapsed();
        let choice = cull::choose(object, fact.as_ref(), &scene.camera, aspect);
        b.facts.push(fact);
        let started = Instant::now();
        let format = VertexFormat::new(
            object.shading,
            scene.has_point_light(),
            object.mesh.colors.is_some(),
            options.normals,
        );
        // The draw's cull mode is the frame's (see `submit_frame`); the prepared kind has none.
        let pipeline = MeshPipeline {
            shading: object.shading,
            lights: scene.lights.len() as u32,
            cull: Cull::None,
            format,
            // A flat colour without a texture is the same at every sample: shaded once.
            per_sample: scene.shades_per_sample() && (format.textured || !format.face),
            alpha_mask: format.textured && object.material.alpha_cutoff.is_some(),
        };
        let current = MeshPipeline {
            cull: choice.cull,
            ..pipeline
        };
        self.ensure_pipeline(PipelineKind::Mesh(current), pass_key)?;
        b.pipeline_time += started.elapsed();
        let started = Instant::now();
        let key = (Arc::as_ptr(&object.mesh), Some(format));
        let mesh = shared(&mut b.mesh_index, &mut b.meshes, key, || {
            let packed = vertex_data(&object.mesh, format)?;
            // Flat shading drops degenerate triangles; a mesh of nothing else draws nothing
            // (as its other modes draw nothing visible), with no zero-sized buffer.
            if packed.vertices == 0 || packed.indices.is_empty() {
                return Ok(None);
            }
            b.mesh_vertices += packed.vertices;
            let vertices = self.upload_static(
                "vertices",
                bytemuck::cast_slice(&packed.data),
                vk::BufferUsageFlags::VERTEX_BUFFER,
                options.staged,
            )?;
            b.uploaded += vertices.size();
            let indices = self.upload_static(
                "indices",
                bytemuck::cast_slice(&packed.indices),
                vk::BufferUsageFlags::INDEX_BUFFER,
                options.staged,
            )?;
            b.uploaded += indices.size();
            Ok(Some(MeshBuffers {
                vertices,
                indices: Some(indices),
                count: packed.indices.len() as u32,
            }))
        })?;
        b.upload_time += started.elapsed();
        if let Some(mesh) = mesh {
            b.draws.push(DrawItem {
                kind: PipelineKind::Mesh(pipeline),
                object: k,
                mesh,
                line_width: None,
            });
        }
        Ok(())
    }

    /// Object `k`'s texture, uploaded once however many materials share it, bound to its
    /// textured set.
    fn prepare_texture(
        &mut self,
        b: &mut Builder,
        k: usize,
        object: &Object,
        sets: [vk::DescriptorSet; FRAMES_IN_FLIGHT],
    ) -> Result<()> {
        let t = object.material.texture.as_ref().ok_or_else(|| Error::Scene {
            path: None,
            message: format!("object {}: textured shading without a texture", k + 1),
        })?;
        let started = Instant::now();
        let index = shared(&mut b.texture_index, &mut b.textures, Arc::as_ptr(t), || {
            b.uploaded += t.rgba.len() as u64;
            self.upload_texture(t).map(Some)
        })?;
        b.upload_time += started.elapsed();
        if let Some(i) = index {
            let desc = sampler_desc(&t.sampling);
            if !self.samplers.contains_key(&desc) {
                let sampler = Sampler::new(&self.device, &desc)?;
                self.samplers.insert(desc, sampler);
            }
            for set in sets {
                gpu::write_texture_descriptor(&self.device, set, 1, &b.textures[i], &self.samplers[&desc]);
            }
        }
        Ok(())
    }

    /// Object `k`'s silhouette edges, `width` px wide: one line list per mesh (none for a mesh
    /// without edges).
    fn prepare_edges(
        &mut self,
        b: &mut Builder,
        k: usize,
        object: &Object,
        width: f32,
        (pass_key, staged, analysis): (PassKey, bool, &SceneAnalysis),
    ) -> Result<()> {
        let widest = self.device.max_line_width();
        if width > widest {
            return Err(Error::limit(
                "silhouette width",
                width,
                format!("at most {widest} px on this device (wideLines / lineWidthRange)"),
            ));
        }
        let started = Instant::now();
        self.ensure_pipeline(PipelineKind::Edges, pass_key)?;
        b.pipeline_time += started.elapsed();
        let key = (Arc::as_ptr(&object.mesh), None);
        let mesh = shared(&mut b.mesh_index, &mut b.meshes, key, || {
            let started = Instant::now();
            let data = match analysis.edges(&object.mesh) {
                Some(edges) => edge_data(&edges),
                None => edge_data(&crate::mesh::edges(&object.mesh)),
            };
            b.adjacency_time += started.elapsed();
            if data.is_empty() {
                return Ok(None);
            }
            let vertices = self.upload_static(
                "edges",
                bytemuck::cast_slice(&data),
                vk::BufferUsageFlags::VERTEX_BUFFER,
                staged,
            )?;
            b.uploaded += vertices.size();
            Ok(Some(MeshBuffers {
                vertices,
                indices: None,
                count: (data.len() / 12) as u32,
            }))
        })?;
        if let Some(mesh) = mesh {
            b.draws.push(DrawItem {
                kind: PipelineKind::Edges,
                object: k,
                mesh,
                line_width: Some(width),
            });
        }
        Ok(())
    }
}

/// What `prepare_analysed` gathers object by object.
#[derive(Default)]
struct Builder {
    draws: Vec<DrawItem>,
    facts: Vec<Option<MeshFacts>>,
    sets: Vec<([[vk::DescriptorSet; 2]; FRAMES_IN_FLIGHT], u32)>,
    meshes: Vec<MeshBuffers>,
    /// Per (mesh, vertex format; `None` for silhouette edges): its index in `meshes`, or
    /// `None` when it has nothing to draw.
    mesh_index: HashMap<(*const crate::mesh::Mesh, Option<VertexFormat>), Option<usize>>,
    textures: Vec<Image>,
    texture_index: HashMap<*const Texture, Option<usize>>,
    mesh_vertices: usize,
    uploaded: u64,
    pipeline_time: Duration,
    adjacency_time: Duration,
    upload_time: Duration,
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
fn sampler_desc(s: &crate::scene::Sampling) -> gpu::SamplerDesc {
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
    gpu::SamplerDesc {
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
