//! Render targets: the attachments and readback buffer of one output size and format per
//! frame-in-flight slot, and how a frame's pixels reach the host.

use ash::vk;

use std::sync::Arc;
use std::time::Instant;

use super::program::{PassKey, FLOAT_FORMAT, ID_FORMAT, NORMAL_FORMAT};
use super::DrawOptions;
use crate::vk::{
    self as gpu, Buffer, BufferDesc, Commands, Device, FrameRecording, Framebuffer, Image, ImageDesc, MemoryUse,
    RecordedDraw, RenderPass,
};
use crate::{Error, Frame, Result};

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
    /// The output passes drawn: normal, id, and a multisampled frame's depth.
    normal: Option<PassTarget>,
    id: Option<PassTarget>,
    depth_bits: Option<PassTarget>,
}

/// One output pass's attachment and readback.
struct PassTarget {
    /// Drawn into: multisampled when the frame is.
    attachment: Image,
    /// A multisampled attachment's resolve (Vulkan's rule per format), read back instead.
    resolve: Option<Image>,
    readback: Buffer,
}

impl PassTarget {
    /// The single-sample image the host's copy reads.
    fn read(&self) -> &Image {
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

/// What a frame draws, from its prepared scene: everything a slot records but its target.
pub(super) struct SlotFrame<'a> {
    pub(super) render_pass: &'a RenderPass,
    pub(super) extent: vk::Extent2D,
    pub(super) clear: [f32; 4],
    pub(super) uniforms: &'a Buffer,
    pub(super) draws: Vec<RecordedDraw<'a>>,
    pub(super) shadows: Option<crate::vk::ShadowRecording<'a>>,
}

impl Target {
    /// The clear values of its attachments after colour and depth: a resolve attachment's
    /// (not used), then each pass's, its resolve's after it. Background: normal 0, id and
    /// depth bits u32::MAX and 0 (the far plane).
    fn extra_clears(&self) -> Vec<vk::ClearValue> {
        let colour = |float32| vk::ClearValue {
            color: vk::ClearColorValue { float32 },
        };
        let uint = |v| vk::ClearValue {
            color: vk::ClearColorValue { uint32: [v; 4] },
        };
        let mut clears: Vec<vk::ClearValue> = self.resolve.iter().map(|_| colour([0.0; 4])).collect();
        for (pass, clear) in [
            (&self.normal, colour([0.0; 4])),
            (&self.id, uint(u32::MAX)),
            (&self.depth_bits, uint(0)),
        ] {
            if let Some(pass) = pass {
                clears.push(clear);
                clears.extend(pass.resolve.iter().map(|_| clear));
            }
        }
        clears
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

    /// Waits for its frame, if one is pending.
    pub(super) fn wait(&self) -> Result<()> {
        self.commands.wait()
    }

    /// Records and submits a frame of `draws` into its target for `extent` and `pass_key`
    /// (made by `ensure_target`), reading the depth back when `depth_read`. The slot must be
    /// idle; the submission's time.
    pub(super) fn submit(&mut self, frame: SlotFrame<'_>, pass_key: PassKey, depth_read: bool) -> Result<Instant> {
        let t = find_target(&self.targets, frame.extent, pass_key)?;
        self.commands.record_frame(&FrameRecording {
            render_pass: frame.render_pass,
            framebuffer: &t.framebuffer,
            extent: frame.extent,
            clear: frame.clear,
            color: t.resolve.as_ref().unwrap_or(&t.color),
            attachments: [Some(&t.color), Some(&t.depth), t.resolve.as_ref()]
                .into_iter()
                .flatten()
                .collect(),
            extra_clears: t.extra_clears(),
            extras: [&t.normal, &t.id, &t.depth_bits]
                .into_iter()
                .flatten()
                .map(|o| (o.read(), &o.readback))
                .collect(),
            readback: t.readback.as_ref(),
            uniforms: frame.uniforms,
            depth: if depth_read {
                t.depth_readback.as_ref().map(|b| (&t.depth, b))
            } else {
                None
            },
            draws: frame.draws,
            shadows: frame.shadows,
        })?;
        let started = Instant::now();
        self.commands.submit()?;
        Ok(started)
    }

    /// Waits for the frame submitted at `started` into its target for `extent` and
    /// `pass_key`, and reads back what `options` ask for.
    pub(super) fn read(
        &mut self,
        extent: vk::Extent2D,
        pass_key: PassKey,
        options: DrawOptions,
        started: Instant,
    ) -> Result<Frame> {
        self.commands.wait()?;
        let gpu_wall = started.elapsed();
        let gpu_time = self.commands.frame_gpu_time()?;
        let t = find_target(&self.targets, extent, pass_key)?;
        // Mapped memory's alignment is the allocator's: copied out, not cast in place.
        let depth: Option<Vec<f32>> = match (&t.depth_readback, options.coverage || options.depth) {
            (Some(b), true) => Some(bytemuck::pod_collect_to_vec(b.bytes()?)),
            _ => None,
        };
        let covered = (depth.as_ref())
            .filter(|_| options.coverage)
            .map(|d| d.iter().map(|&z| z > 0.0).collect());
        // A multisampled frame's depth arrives as one sample's bits.
        let depth_ndc = match &t.depth_bits {
            Some(o) => Some(bytemuck::pod_collect_to_vec::<u8, f32>(o.readback.bytes()?)),
            None => depth.filter(|_| options.depth),
        };
        // The pixels, from the readback buffer or, read in place, from the colour image.
        let bytes: Vec<u8> = match &t.readback {
            Some(b) => b.bytes()?.to_vec(),
            None => (t.color.read_pixels(format_bytes(pass_key.format) as usize)?).ok_or(Error::Internal(
                "an in-place readback of an image the host cannot see".into(),
            ))?,
        };
        let (rgba, float) = decode(bytes, pass_key.format);
        // A multisampled normal is the mean of its samples' (the background's 0 among them),
        // made unit length again.
        let normal = match &t.normal {
            Some(o) => Some(
                bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(o.readback.bytes()?)
                    .into_iter()
                    .flat_map(|[x, y, z, _]| {
                        let len = (x * x + y * y + z * z).sqrt();
                        [x, y, z].map(|c| if len > 0.0 { c / len } else { 0.0 })
                    })
                    .collect(),
            ),
            None => None,
        };
        let ids = match &t.id {
            Some(o) => Some(bytemuck::pod_collect_to_vec(o.readback.bytes()?)),
            None => None,
        };
        Ok(Frame {
            width: extent.width,
            height: extent.height,
            rgba,
            gpu_wall,
            gpu_time,
            covered,
            depth_ndc,
            float,
            normal,
            ids,
        })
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

/// The target for `extent` and `pass_key` among `targets`.
fn find_target(targets: &[Target], extent: vk::Extent2D, pass_key: PassKey) -> Result<&Target> {
    (targets.iter())
        .find(|t| t.extent == extent && t.pass == pass_key)
        .ok_or(Error::Internal("no render target for the prepared pass".into()))
}

/// A frame's pixels as RGBA8, from the bytes read back in `format`; a float frame also keeps
/// its raw values, and its RGBA8 is what a UNORM attachment would have stored.
fn decode(bytes: Vec<u8>, format: vk::Format) -> (Vec<u8>, Option<Vec<[f32; 4]>>) {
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
