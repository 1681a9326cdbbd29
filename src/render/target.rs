//! Render targets: the attachments and readback buffer of one output size and format per
//! frame-in-flight slot, and how a frame's pixels reach the host.

use ash::vk;

use super::program::{bytes_per_pixel, PassKey, FLOAT_FORMAT, ID_FORMAT, NORMAL_FORMAT};
use super::Renderer;
use crate::vk::{self as gpu, Buffer, BufferDesc, Framebuffer, Image, ImageDesc, MemoryUse};
use crate::{Error, Result};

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

impl Renderer {
    /// Slot `slot`'s target for `extent` and `pass_key`, if it has one.
    pub(super) fn target(&self, slot: usize, extent: vk::Extent2D, pass_key: PassKey) -> Option<&Target> {
        self.targets[slot]
            .iter()
            .find(|t| t.extent == extent && t.pass == pass_key)
    }

    /// Makes sure slot `slot` (idle) has a target for `extent` and `pass_key`.
    pub(super) fn ensure_target(&mut self, slot: usize, extent: vk::Extent2D, pass_key: PassKey) -> Result<()> {
        if self.target(slot, extent, pass_key).is_some() {
            return Ok(());
        }
        if self.targets[slot].len() >= 2 {
            self.targets[slot].remove(0);
        }
        let PassKey {
            format,
            samples,
            host_read,
            outputs,
        } = pass_key;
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
                    mip_levels: 1,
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
        let readback_of = |name, bytes_per_pixel| {
            Buffer::new(
                &self.device,
                &BufferDesc {
                    name,
                    size: extent.width as u64 * extent.height as u64 * bytes_per_pixel,
                    usage: vk::BufferUsageFlags::TRANSFER_DST,
                    memory: MemoryUse::Readback,
                },
            )
        };
        let pass_output = |asked: bool, name, format, bytes| -> Result<Option<PassTarget>> {
            if !asked {
                return Ok(None);
            }
            let colour = vk::ImageAspectFlags::COLOR;
            let attachment = image(name, format, colour_usage | colour_extra, colour, samples, false)?;
            let one = vk::SampleCountFlags::TYPE_1;
            let resolve = (!single)
                .then(|| image("pass resolve", format, colour_usage | readable, colour, one, false))
                .transpose()?;
            Ok(Some(PassTarget {
                attachment,
                resolve,
                readback: readback_of("pass readback", bytes)?,
            }))
        };
        let normal = pass_output(outputs.normal, "normal attachment", NORMAL_FORMAT, 16)?;
        let id = pass_output(outputs.id, "id attachment", ID_FORMAT, 4)?;
        let depth_bits = pass_output(outputs.depth, "depth-bits attachment", ID_FORMAT, 4)?;
        let pass = self
            .passes
            .get(&pass_key)
            .ok_or(Error::Internal(format!("no render pass for {pass_key:?}")))?;
        let extras: Vec<&Image> = [&normal, &id, &depth_bits]
            .into_iter()
            .flatten()
            .flat_map(PassTarget::views)
            .collect();
        let framebuffer = Framebuffer::new(&self.device, pass, &color, &depth, resolve.as_ref(), &extras, extent)?;
        let readback = match host_read {
            true => None,
            false => Some(readback_of("readback", bytes_per_pixel(format))?),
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
    let raw: Vec<[f32; 4]> = bytes
        .chunks_exact(16)
        .map(|px| std::array::from_fn(|c| f32::from_ne_bytes([px[4 * c], px[4 * c + 1], px[4 * c + 2], px[4 * c + 3]])))
        .collect();
    let rgba = raw
        .iter()
        .flat_map(|p| p.map(|v| crate::metrics::unorm8(v as f64)))
        .collect();
    (rgba, Some(raw))
}
