//! The frame: turn a [`Scene`] into GPU buffers once ([`Renderer::prepare`]), then draw and
//! read back as often as wanted ([`Renderer::draw`]).
//!
//! Design: the renderer owns the device, one command buffer and fence, the descriptor set
//! layout, one render pass per colour format, one pipeline per (shading, format) — created
//! the first time a scene needs it and reused afterwards — and the attachments of the last
//! output size. A [`Prepared`] scene owns its vertex, index and uniform buffers. Nothing is
//! created per frame in `draw` unless the output size or format changed.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::DMat4;

use crate::scene::{Light, Object, Scene};
use crate::shading::{Interpolation, Shading};
use crate::vk::{
    self as gpu, Buffer, BufferDesc, Commands, DescriptorPool, DescriptorSetLayout, Device, DeviceSelector,
    FrameRecording, Framebuffer, GraphicsPipelineDesc, Image, ImageDesc, Instance, InstanceDesc, MemoryUse, Pipeline,
    PipelineLayout, RenderPass, ShaderModule, ValidationLog, VertexLayout,
};
use crate::{Error, Result};

macro_rules! spirv {
    ($($name:literal),* $(,)?) => {
        &[$(($name, include_bytes!(concat!(env!("OUT_DIR"), "/", $name)) as &[u8])),*]
    };
}

/// The SPIR-V compiled by build.rs.
const SPIRV: &[(&str, &[u8])] = spirv!(
    "mesh.vert.spv",
    "mesh-face.vert.spv",
    "mesh-uv.vert.spv",
    "mesh-face-uv.vert.spv",
    "mesh.frag.spv",
    "mesh-uv.frag.spv",
);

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
struct DrawUniforms {
    model: [f32; 16],
    view_proj: [f32; 16],
    normal_matrix: [f32; 16],
    light_vec: [f32; 4],
    light_color: [f32; 4],
    ambient: [f32; 4],
    albedo: [f32; 4],
    specular: [f32; 4],
    gooch: [f32; 4],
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
        let light_vec = match scene.light {
            Light::Directional { direction, .. } => direction.extend(0.0),
            Light::Point { position, .. } => (position - cam.eye).extend(1.0),
        };
        let m = &object.material;
        let f32m = |m: DMat4| m.as_mat4().to_cols_array();
        Ok(DrawUniforms {
            model: f32m(model),
            view_proj: f32m(cam.view_projection(aspect)),
            normal_matrix: f32m(normal),
            light_vec: light_vec.as_vec4().to_array(),
            light_color: rgb1(scene.light.color(), 0.0),
            ambient: rgb1(scene.ambient, 0.0),
            albedo: rgb1(m.color, 1.0),
            specular: rgb1(m.specular, m.shininess),
            gooch: [m.gooch.b, m.gooch.y, m.gooch.alpha, m.gooch.beta],
        })
    }
}

/// The interleaved vertex layout `shading` needs: position and normal always, the face
/// centroid for face shading, texture coordinates when textured — nothing else.
fn vertex_layout(shading: Shading) -> VertexLayout {
    let f3 = vk::Format::R32G32B32_SFLOAT;
    let mut attributes = vec![(0, f3, 0), (1, f3, 12)];
    let mut stride = 24;
    if shading.interpolation == Interpolation::Face {
        attributes.push((2, f3, stride));
        stride += 12;
    }
    if shading.textured {
        attributes.push((3, vk::Format::R32G32_SFLOAT, stride));
        stride += 8;
    }
    VertexLayout { stride, attributes }
}

/// Interleaved vertex data (in `vertex_layout(shading)`) and indices for `mesh`. Face shading
/// de-indexes the mesh so each corner carries its triangle's normal and centroid; degenerate
/// triangles (no normal, no area) are dropped there.
fn vertex_data(mesh: &crate::mesh::Mesh, shading: Shading) -> Result<(Vec<f32>, Option<Vec<u32>>)> {
    let uv = if shading.textured {
        Some(mesh.texcoords.as_ref().ok_or_else(|| Error::Mesh {
            path: mesh.name.clone().into(),
            line: None,
            message: "textured shading needs texture coordinates and the mesh has none".into(),
        })?)
    } else {
        None
    };
    let stride = vertex_layout(shading).stride;
    let floats = stride as usize / 4;
    if shading.interpolation == Interpolation::Face {
        let mut data = Vec::with_capacity(mesh.indices.len() * floats);
        for t in 0..mesh.triangle_count() {
            let Some(n) = mesh.face_normal(t) else { continue };
            let c = mesh.face_centroid(t);
            for i in mesh.triangle(t) {
                data.extend_from_slice(&mesh.positions[i]);
                data.extend_from_slice(&n.as_vec3().to_array());
                data.extend_from_slice(&c.as_vec3().to_array());
                if let Some(uv) = uv {
                    data.extend_from_slice(&uv[i]);
                }
            }
        }
        Ok((data, None))
    } else {
        let mut data = Vec::with_capacity(mesh.positions.len() * floats);
        for i in 0..mesh.positions.len() {
            data.extend_from_slice(&mesh.positions[i]);
            data.extend_from_slice(&mesh.normals[i]);
            if let Some(uv) = uv {
                data.extend_from_slice(&uv[i]);
            }
        }
        Ok((data, Some(mesh.indices.clone())))
    }
}

/// One draw of a prepared scene.
struct DrawItem {
    shading: Shading,
    uniform_offset: u32,
    vertices: Buffer,
    indices: Option<Buffer>,
    count: u32,
}

/// A scene uploaded to the GPU, ready to be drawn any number of times.
pub struct Prepared {
    draws: Vec<DrawItem>,
    // Read by the GPU through `set`.
    _uniforms: Buffer,
    set: vk::DescriptorSet,
    // Frees `set`; after `draws`/`uniforms` in drop order is irrelevant (no GPU work pending).
    _pool: DescriptorPool,
    extent: vk::Extent2D,
    format: vk::Format,
    clear: [f32; 4],
    triangles: usize,
    uploaded_bytes: u64,
}

impl Prepared {
    /// Bytes copied into GPU buffers for this scene.
    pub fn uploaded_bytes(&self) -> u64 {
        self.uploaded_bytes
    }

    /// Triangles drawn per frame.
    pub fn triangles(&self) -> usize {
        self.triangles
    }
}

/// The attachments and readback buffer for one output size and format.
struct Target {
    extent: vk::Extent2D,
    format: vk::Format,
    // Drop order: framebuffer before the images it refers to.
    framebuffer: Framebuffer,
    color: Image,
    _depth: Image,
    readback: Buffer,
}

/// A rendered frame in host memory: RGBA8, row 0 at the top.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, rows top to bottom.
    pub rgba: Vec<u8>,
    /// Submit-to-fence wall time of the frame.
    pub gpu_wall: Duration,
}

impl Frame {
    /// The pixel at (x, y), (0, 0) top-left.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = 4 * (y as usize * self.width as usize + x as usize);
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }

    /// Writes the frame as an RGB PNG. The file appears complete or not at all: it is written
    /// to a temporary file in the same folder and renamed over `path`.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let rgb: Vec<u8> = self.rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let io = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut builder = tempfile::Builder::new();
        // tempfile creates 0600 files; an output image is an ordinary file (0644 before umask).
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644));
        let mut tmp = builder
            .prefix(".ashade-")
            .suffix(".png.part")
            .tempfile_in(folder)
            .map_err(io)?;
        {
            use image::ImageEncoder;
            let writer = std::io::BufWriter::new(tmp.as_file_mut());
            image::codecs::png::PngEncoder::new(writer)
                .write_image(&rgb, self.width, self.height, image::ExtendedColorType::Rgb8)
                .map_err(|e| Error::Image {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                })?;
        }
        tmp.as_file().sync_all().map_err(io)?;
        tmp.persist(path).map_err(|e| io(e.error))?;
        Ok(())
    }
}

/// The offscreen renderer.
pub struct Renderer {
    // Field order is drop order: everything that holds an `Arc<Device>` goes first.
    target: Option<Target>,
    pipelines: HashMap<(Shading, vk::Format), Pipeline>,
    passes: HashMap<vk::Format, RenderPass>,
    modules: HashMap<&'static str, ShaderModule>,
    pipeline_layout: PipelineLayout,
    set_layout: DescriptorSetLayout,
    commands: Commands,
    pipelines_created: usize,
    device: Arc<Device>,
    log: Arc<ValidationLog>,
}

impl Renderer {
    /// Creates instance, device and the long-lived objects.
    pub fn new(desc: &RendererDesc) -> Result<Renderer> {
        let instance = Instance::new(&InstanceDesc {
            validation: desc.validation,
        })?;
        let log = instance.validation_log();
        let device = Device::new(&instance, &desc.device)?;
        let bindings = [vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)];
        let set_layout = DescriptorSetLayout::new(&device, &bindings, "draw set layout")?;
        let pipeline_layout = PipelineLayout::new(&device, &[&set_layout], "mesh pipeline layout")?;
        Ok(Renderer {
            target: None,
            pipelines: HashMap::new(),
            passes: HashMap::new(),
            modules: HashMap::new(),
            pipeline_layout,
            set_layout,
            commands: Commands::new(&device)?,
            pipelines_created: 0,
            device,
            log,
        })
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

    fn ensure_pipeline(&mut self, shading: Shading, format: vk::Format) -> Result<()> {
        if self.pipelines.contains_key(&(shading, format)) {
            return Ok(());
        }
        if !self.passes.contains_key(&format) {
            let pass = gpu::create_render_pass(&self.device, format)?;
            self.passes.insert(format, pass);
        }
        let face = shading.interpolation == Interpolation::Face;
        let vert = match (face, shading.textured) {
            (false, false) => "mesh.vert.spv",
            (true, false) => "mesh-face.vert.spv",
            (false, true) => "mesh-uv.vert.spv",
            (true, true) => "mesh-face-uv.vert.spv",
        };
        let frag = if shading.textured {
            "mesh-uv.frag.spv"
        } else {
            "mesh.frag.spv"
        };
        let (vert, frag) = (self.module(vert)?, self.module(frag)?);
        let layout = vertex_layout(shading);
        let vm = &self.modules.values().find(|m| m.raw == vert);
        let fm = &self.modules.values().find(|m| m.raw == frag);
        let (Some(vm), Some(fm), Some(pass)) = (vm, fm, self.passes.get(&format)) else {
            return Err(Error::Shader {
                name: "mesh",
                message: "module missing".into(),
            });
        };
        let name = format!("pipeline {shading:?} {format:?}");
        let spec = [
            (0, shading.interpolation.spec_constant()),
            (1, shading.model.spec_constant()),
        ];
        let pipeline = gpu::create_graphics_pipeline(
            &self.device,
            &GraphicsPipelineDesc {
                name: &name,
                vertex: vm,
                fragment: fm,
                spec_constants: &spec,
                layout: &layout,
                pipeline_layout: &self.pipeline_layout,
                render_pass: pass,
            },
        )?;
        self.pipelines.insert((shading, format), pipeline);
        self.pipelines_created += 1;
        Ok(())
    }

    /// Validates `scene`, creates the pipelines it needs (once per renderer), and uploads its
    /// meshes and uniforms.
    pub fn prepare(&mut self, scene: &Scene) -> Result<Prepared> {
        scene.validate()?;
        let (w, h) = scene.size;
        let max = self.device.max_image_dimension();
        if w > max || h > max {
            return Err(Error::limit(
                "output size",
                format!("{w}x{h}"),
                format!("1x1 to {max}x{max} (maxImageDimension2D of this device)"),
            ));
        }
        let format = if scene.srgb {
            vk::Format::R8G8B8A8_SRGB
        } else {
            vk::Format::R8G8B8A8_UNORM
        };
        let align = self.device.limits.min_uniform_buffer_offset_alignment.max(16);
        let block = std::mem::size_of::<DrawUniforms>() as u64;
        let stride = block.div_ceil(align) * align;

        let mut uniforms = Buffer::new(
            &self.device,
            &BufferDesc {
                name: "draw uniforms",
                size: stride * scene.objects.len() as u64,
                usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                memory: MemoryUse::Upload,
            },
        )?;
        let mut draws = Vec::with_capacity(scene.objects.len());
        let mut uploaded = uniforms.size();
        for (k, object) in scene.objects.iter().enumerate() {
            self.ensure_pipeline(object.shading, format)?;
            let u = DrawUniforms::new(scene, object)?;
            let offset = stride * k as u64;
            uniforms.write(offset, bytemuck::bytes_of(&u))?;
            let (data, indices) = vertex_data(&object.mesh, object.shading)?;
            let upload = |name: &str, bytes: &[u8], usage| -> Result<Buffer> {
                let mut b = Buffer::new(
                    &self.device,
                    &BufferDesc {
                        name,
                        size: bytes.len() as u64,
                        usage,
                        memory: MemoryUse::Upload,
                    },
                )?;
                b.write(0, bytes)?;
                Ok(b)
            };
            let vertices = upload(
                "vertices",
                bytemuck::cast_slice(&data),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?;
            uploaded += vertices.size();
            let (count, indices) = match indices {
                Some(ix) => {
                    let b = upload("indices", bytemuck::cast_slice(&ix), vk::BufferUsageFlags::INDEX_BUFFER)?;
                    uploaded += b.size();
                    (ix.len() as u32, Some(b))
                }
                None => {
                    let floats = vertex_layout(object.shading).stride as usize / 4;
                    ((data.len() / floats) as u32, None)
                }
            };
            draws.push(DrawItem {
                shading: object.shading,
                uniform_offset: offset as u32,
                vertices,
                indices,
                count,
            });
        }
        let pool = DescriptorPool::new(
            &self.device,
            1,
            &[vk::DescriptorPoolSize {
                ty: vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC,
                descriptor_count: 1,
            }],
            "draw descriptor pool",
        )?;
        let set = pool.allocate(&self.device, &self.set_layout)?;
        gpu::write_uniform_descriptor(&self.device, set, 0, &uniforms, block);
        let bg = scene.background;
        Ok(Prepared {
            draws,
            _uniforms: uniforms,
            set,
            _pool: pool,
            extent: vk::Extent2D { width: w, height: h },
            format,
            clear: [bg[0], bg[1], bg[2], 1.0],
            triangles: scene.triangle_count(),
            uploaded_bytes: uploaded,
        })
    }

    fn ensure_target(&mut self, extent: vk::Extent2D, format: vk::Format) -> Result<()> {
        if self
            .target
            .as_ref()
            .is_some_and(|t| t.extent == extent && t.format == format)
        {
            return Ok(());
        }
        self.target = None;
        let color = Image::new(
            &self.device,
            &ImageDesc {
                name: "colour attachment",
                extent,
                format,
                usage: vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
                aspect: vk::ImageAspectFlags::COLOR,
                samples: vk::SampleCountFlags::TYPE_1,
            },
        )?;
        let depth = Image::new(
            &self.device,
            &ImageDesc {
                name: "depth attachment",
                extent,
                format: gpu::DEPTH_FORMAT,
                usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
                aspect: vk::ImageAspectFlags::DEPTH,
                samples: vk::SampleCountFlags::TYPE_1,
            },
        )?;
        let pass = self
            .passes
            .get(&format)
            .ok_or(Error::Unsupported(format!("render pass for {format:?}")))?;
        let framebuffer = Framebuffer::new(&self.device, pass, &color, &depth, extent)?;
        let readback = Buffer::new(
            &self.device,
            &BufferDesc {
                name: "readback",
                size: extent.width as u64 * extent.height as u64 * 4,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                memory: MemoryUse::Readback,
            },
        )?;
        self.target = Some(Target {
            extent,
            format,
            framebuffer,
            color,
            _depth: depth,
            readback,
        });
        Ok(())
    }

    /// Draws a prepared scene and reads the image back.
    pub fn draw(&mut self, p: &Prepared) -> Result<Frame> {
        self.ensure_target(p.extent, p.format)?;
        let (Some(t), Some(pass)) = (self.target.as_ref(), self.passes.get(&p.format)) else {
            return Err(Error::Unsupported("render target".into()));
        };
        let mut draws = Vec::with_capacity(p.draws.len());
        for d in &p.draws {
            let pipeline = self
                .pipelines
                .get(&(d.shading, p.format))
                .ok_or(Error::Unsupported("a scene prepared by another renderer".into()))?;
            draws.push((pipeline, d.uniform_offset, &d.vertices, d.indices.as_ref(), d.count));
        }
        self.commands.record_frame(&FrameRecording {
            render_pass: pass,
            framebuffer: &t.framebuffer,
            extent: p.extent,
            clear: p.clear,
            color: &t.color,
            readback: &t.readback,
            set: p.set,
            pipeline_layout: &self.pipeline_layout,
            draws,
        })?;
        let start = Instant::now();
        self.commands.submit_and_wait()?;
        let gpu_wall = start.elapsed();
        Ok(Frame {
            width: p.extent.width,
            height: p.extent.height,
            rgba: t.readback.bytes().to_vec(),
            gpu_wall,
        })
    }
}
