//! Render targets: the attachments and readback buffer of one output size and format per
//! frame-in-flight slot, and how a frame's pixels reach the host.

use ash::vk;

use super::program::{PassKey, FLOAT_FORMAT, ID_FORMAT, NORMAL_FORMAT};
use std::sync::Arc;

use crate::vk::{
    self as gpu, Buffer, BufferDesc, Commands, Device, Framebuffer, Image, ImageDesc, MemoryUse, RenderPass,
};
use crate::Result;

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

/// The attachments and readback buffer for one output size and format.
pub(super) struct Target {
    pub(super) extent: vk::Extent2D,
    pub(super) pass: PassKey,
    // Drop order: framebuffer before the images it refers to.
    pub(super) framebuffer: Framebuffer,
    pub(super) color: Image,
    /// The single-sample image a multisampled colour is resolved into.
    pub(super) resolve: Option<Image>,
    pub(super) depth: Image,
    /// `None` when the host reads `color` in place.
    pub(super) readback: Option<Buffer>,
    /// Allocated the first time a frame asks for coverage.
    pub(super) depth_readback: Option<Buffer>,
    /// The output passes drawn: normal, id, and a multisampled frame's depth.
    pub(super) normal: Option<PassTarget>,
    pub(super) id: Option<PassTarget>,
    pub(super) depth_bits: Option<PassTarget>,
}

/// One output pass's attachment and readback.
pub(super) struct PassTarget {
    /// Drawn into: multisampled when the frame is.
    pub(super) attachment: Image,
    /// A multisampled attachment's resolve (Vulkan's rule per format), read back instead.
    pub(super) resolve: Option<Image>,
    pub(super) readback: Buffer,
}

impl PassTarget {
    /// The single-sample image the host's copy reads.
    pub(super) fn read(&self) -> &Image {
        self.resolve.as_ref().unwrap_or(&self.attachment)
    }

    /// The framebuffer's views of it: the attachment, then its resolve.
    fn views(&self) -> impl Iterator<Item = &Image> {
        std::iter::once(&self.attachment).chain(self.resolve.as_ref())
    }
}

/// One image of a target, as it is created.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct ImageSpec {
    pub(super) name: &'static str,
    pub(super) format: vk::Format,
    pub(super) usage: vk::ImageUsageFlags,
    pub(super) aspect: vk::ImageAspectFlags,
    pub(super) samples: vk::SampleCountFlags,
    pub(super) host_readable: bool,
}

impl ImageSpec {
    pub(super) fn bytes(&self, extent: vk::Extent2D) -> u64 {
        extent.width as u64 * extent.height as u64 * format_bytes(self.format) * self.samples.as_raw() as u64
    }
}

/// One output pass's images and its readback buffer's bytes per pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct PassSpec {
    pub(super) attachment: ImageSpec,
    pub(super) resolve: Option<ImageSpec>,
    pub(super) readback_bpp: u64,
}

/// What a frame slot's target for one pass holds: the one description `ensure_target`
/// creates from and the plan lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct TargetSpec {
    pub(super) color: ImageSpec,
    pub(super) depth: ImageSpec,
    pub(super) resolve: Option<ImageSpec>,
    /// Bytes per pixel of the colour readback buffer; `None` when the host reads in place.
    pub(super) readback_bpp: Option<u64>,
    /// A buffer the depth attachment is copied into (coverage, a single-sample depth pass).
    pub(super) depth_readback: bool,
    /// The normal, id and depth-bits passes.
    pub(super) passes: [Option<PassSpec>; 3],
}

/// Bytes per texel of the formats targets and textures use.
pub(super) fn format_bytes(format: vk::Format) -> u64 {
    match format {
        FLOAT_FORMAT => 16,
        _ => 4,
    }
}

impl TargetSpec {
    /// The target of `pass`, with a depth readback buffer when `depth_readback`.
    pub(super) fn new(pass: PassKey, depth_readback: bool) -> TargetSpec {
        let PassKey {
            format,
            samples,
            host_read,
            outputs,
        } = pass;
        let single = samples == vk::SampleCountFlags::TYPE_1;
        let one = vk::SampleCountFlags::TYPE_1;
        let colour = vk::ImageAspectFlags::COLOR;
        let attach = vk::ImageUsageFlags::COLOR_ATTACHMENT;
        let readable = vk::ImageUsageFlags::TRANSFER_SRC;
        // Multisampled attachments live only inside the pass.
        let extra = match single {
            true => readable,
            false => vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
        };
        let spec = |name, format, usage, aspect, samples, host_readable| ImageSpec {
            name,
            format,
            usage,
            aspect,
            samples,
            host_readable,
        };
        let pass_spec = |asked: bool, name, format| {
            asked.then(|| PassSpec {
                attachment: spec(name, format, attach | extra, colour, samples, false),
                resolve: (!single).then(|| spec("pass resolve", format, attach | readable, colour, one, false)),
                readback_bpp: format_bytes(format),
            })
        };
        TargetSpec {
            color: spec("colour attachment", format, attach | extra, colour, samples, host_read),
            depth: spec(
                "depth attachment",
                gpu::DEPTH_FORMAT,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | extra,
                vk::ImageAspectFlags::DEPTH,
                samples,
                false,
            ),
            resolve: (!single).then(|| spec("resolve attachment", format, attach | readable, colour, one, false)),
            readback_bpp: (!host_read).then(|| format_bytes(format)),
            depth_readback: depth_readback && single,
            passes: [
                pass_spec(outputs.normal, "normal attachment", NORMAL_FORMAT),
                pass_spec(outputs.id, "id attachment", ID_FORMAT),
                pass_spec(outputs.depth, "depth-bits attachment", ID_FORMAT),
            ],
        }
    }
}

/// One frame in flight: its command buffer and fence, and the targets of the last two (size,
/// pass) it drew — two, so that A/B runs alternating between them do not rebuild targets per
/// frame. Its invariant: nothing of it is changed or dropped while its frame is pending
/// ([`FrameSlot::wait`] first).
pub(super) struct FrameSlot {
    // Drop order: the commands first, whose drop waits for their submission, then the
    // targets that submission drew into.
    commands: Commands,
    targets: Vec<Target>,
}

impl FrameSlot {
    pub(super) fn new(device: &Arc<Device>) -> Result<FrameSlot> {
        Ok(FrameSlot {
            commands: Commands::new(device)?,
            targets: Vec::new(),
        })
    }

    /// Its command buffer.
    pub(super) fn commands(&mut self) -> &mut Commands {
        &mut self.commands
    }

    /// Waits for its frame, if one is pending.
    pub(super) fn wait(&self) -> Result<()> {
        self.commands.wait()
    }

    /// Its command buffer, and its target for `extent` and `pass_key` if it has one: what a
    /// frame records.
    pub(super) fn parts(&mut self, extent: vk::Extent2D, pass_key: PassKey) -> (&mut Commands, Option<&Target>) {
        let t = self.targets.iter().find(|t| t.extent == extent && t.pass == pass_key);
        (&mut self.commands, t)
    }

    /// Its target for `extent` and `pass_key`, if it has one.
    pub(super) fn target(&self, extent: vk::Extent2D, pass_key: PassKey) -> Option<&Target> {
        self.targets.iter().find(|t| t.extent == extent && t.pass == pass_key)
    }

    /// Makes sure this slot (idle) has a target for `extent` and `pass_key` in `render_pass`,
    /// with a depth readback buffer when `depth_read`.
    pub(super) fn ensure_target(
        &mut self,
        device: &Arc<Device>,
        render_pass: &RenderPass,
        extent: vk::Extent2D,
        pass_key: PassKey,
        depth_read: bool,
    ) -> Result<()> {
        let readback_of = |device, name, bpp| {
            Buffer::new(
                device,
                &BufferDesc {
                    name,
                    size: extent.width as u64 * extent.height as u64 * bpp,
                    usage: vk::BufferUsageFlags::TRANSFER_DST,
                    memory: MemoryUse::Readback,
                },
            )
        };
        if let Some(t) = (self.targets.iter_mut()).find(|t| t.extent == extent && t.pass == pass_key) {
            // A later frame asking for depth gets its buffer then.
            if depth_read && t.depth_readback.is_none() {
                t.depth_readback = Some(readback_of(device, "depth readback", 4)?);
            }
            return Ok(());
        }
        if self.targets.len() >= 2 {
            self.targets.remove(0);
        }
        let spec = TargetSpec::new(pass_key, depth_read);
        let image = |s: &ImageSpec| {
            Image::new(
                device,
                &ImageDesc {
                    name: s.name,
                    extent,
                    format: s.format,
                    usage: s.usage,
                    aspect: s.aspect,
                    samples: s.samples,
                    host_readable: s.host_readable,
                    mip_levels: 1,
                },
            )
        };
        let color = image(&spec.color)?;
        let depth = image(&spec.depth)?;
        let resolve = spec.resolve.as_ref().map(image).transpose()?;
        let readback = (spec.readback_bpp)
            .map(|bpp| readback_of(device, "readback", bpp))
            .transpose()?;
        let depth_readback = (spec.depth_readback)
            .then(|| readback_of(device, "depth readback", 4))
            .transpose()?;
        let mut passes = spec.passes.iter().map(|p| -> Result<Option<PassTarget>> {
            let Some(p) = p else { return Ok(None) };
            Ok(Some(PassTarget {
                attachment: image(&p.attachment)?,
                resolve: p.resolve.as_ref().map(image).transpose()?,
                readback: readback_of(device, "pass readback", p.readback_bpp)?,
            }))
        });
        let (normal, id, depth_bits) = (
            passes.next().transpose()?.flatten(),
            passes.next().transpose()?.flatten(),
            passes.next().transpose()?.flatten(),
        );
        let extras: Vec<&Image> = [&normal, &id, &depth_bits]
            .into_iter()
            .flatten()
            .flat_map(PassTarget::views)
            .collect();
        let framebuffer = Framebuffer::new(device, render_pass, &color, &depth, resolve.as_ref(), &extras, extent)?;
        self.targets.push(Target {
            extent,
            pass: pass_key,
            framebuffer,
            color,
            resolve,
            depth,
            readback,
            depth_readback,
            normal,
            id,
            depth_bits,
        });
        Ok(())
    }
}

/// A frame's pixels as RGBA8, from the bytes read back in `format`; a float frame also keeps
/// its raw values, and its RGBA8 is what a UNORM attachment would have stored.
pub(super) fn decode(bytes: Vec<u8>, format: vk::Format) -> (Vec<u8>, Option<Vec<[f32; 4]>>) {
    if format != FLOAT_FORMAT {
        return (bytes, None);
    }
    let raw: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&bytes);
    let rgba = raw
        .iter()
        .flat_map(|p| p.map(|v| crate::metrics::unorm8(v as f64)))
        .collect();
    (rgba, Some(raw))
}
