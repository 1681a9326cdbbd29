//! The uploader: a plan's meshes and textures onto the GPU, written in place where the plan
//! maps them, else copied from one staging buffer in one submission (a staging belt). Its
//! invariant: a prepare's copies are recorded between one `begin_uploads` and one
//! `finish_uploads`, and the staging buffer outlives them.

use std::sync::Arc;

use ash::vk;

use super::plan::{self, Plan};
use crate::vk::{Buffer, BufferDesc, Commands, Device, Image, ImageDesc, MemoryUse};
use crate::{Error, Result};

/// The GPU copy of one mesh in one vertex layout.
pub(super) struct MeshBuffers {
    pub(super) vertices: Buffer,
    pub(super) indices: Option<Buffer>,
    pub(super) count: u32,
}

/// What one upload created: the plan's meshes and textures in its order, and the bytes of
/// texels copied into the textures.
pub(super) struct Uploaded {
    pub(super) meshes: Vec<MeshBuffers>,
    pub(super) textures: Vec<Image>,
    pub(super) texels: u64,
}

/// The command buffer uploads are recorded in.
pub(super) struct Uploader {
    commands: Commands,
}

impl Uploader {
    pub(super) fn new(device: &Arc<Device>) -> Result<Uploader> {
        Ok(Uploader {
            commands: Commands::new(device)?,
        })
    }

    /// Waits for a pending upload, if any.
    pub(super) fn wait(&self) -> Result<()> {
        self.commands.wait()
    }

    /// The plan's meshes and textures on the GPU, in the plan's order.
    pub(super) fn upload(&mut self, device: &Arc<Device>, plan: &Plan) -> Result<Uploaded> {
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
                    Buffer::new(device, &desc)
                })
                .transpose()?,
            next: 0,
        };
        if belt.buffer.is_some() {
            self.commands.begin_uploads()?;
        }
        let mut meshes = Vec::with_capacity(plan.meshes.len());
        for m in &plan.meshes {
            let vertex = vk::BufferUsageFlags::VERTEX_BUFFER;
            let name = if m.indices.is_some() { "vertices" } else { "edges" };
            let vertices = self.static_buffer(device, &mut belt, name, &m.vertices, vertex, plan.staged)?;
            let indices = match &m.indices {
                Some(i) => Some(self.static_buffer(
                    device,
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
                device,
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
            self.commands.copy_image(staging, &image, &levels)?;
            textures.push(image);
        }
        if belt.buffer.is_some() {
            self.commands.finish_uploads()?;
        }
        Ok(Uploaded {
            meshes,
            textures,
            texels,
        })
    }

    /// A static buffer of `bytes` the GPU alone reads: written in place, or when `staged`
    /// created device-local and filled from `belt` by a recorded copy.
    fn static_buffer(
        &mut self,
        device: &Arc<Device>,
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
            let mut b = Buffer::new(device, &desc)?;
            b.write(0, bytes)?;
            return Ok(b);
        }
        desc.usage |= vk::BufferUsageFlags::TRANSFER_DST;
        desc.memory = MemoryUse::Device;
        let dst = Buffer::new(device, &desc)?;
        let (staging, offset) = belt.put(bytes)?;
        self.commands.copy_buffer(staging, offset, &dst)?;
        Ok(dst)
    }
}

/// The staging buffer of one upload, filled front to back.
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
