//! One frame: record and submit it in a frame-in-flight slot, wait for it, read it back.

use std::time::Instant;

use ash::vk;

use super::plan::DrawItem;
use super::program::PassKey;
use super::program::{MeshPipeline, PipelineKind};
use super::target::decode;
use super::{DrawOptions, Prepared, Renderer};
use crate::vk::{FrameRecording, RecordedDraw};
use crate::{Error, Frame, Result};

/// The pass a frame of `p` is drawn in: the prepared one, with the output passes `options`
/// ask for.
fn frame_pass(p: &Prepared, options: DrawOptions) -> PassKey {
    super::plan::frame_pass(p.pass, options)
}

/// The clear values of `t`'s attachments after colour and depth: a resolve attachment's (not
/// used), then each pass's, its resolve's after it. Background: normal 0, id and depth bits
/// u32::MAX and 0 (the far plane).
fn extra_clears(t: &super::target::Target) -> Vec<vk::ClearValue> {
    let colour = |float32| vk::ClearValue {
        color: vk::ClearColorValue { float32 },
    };
    let uint = |v| vk::ClearValue {
        color: vk::ClearColorValue { uint32: [v; 4] },
    };
    let mut clears: Vec<vk::ClearValue> = t.resolve.iter().map(|_| colour([0.0; 4])).collect();
    for (pass, clear) in [
        (&t.normal, colour([0.0; 4])),
        (&t.id, uint(u32::MAX)),
        (&t.depth_bits, uint(0)),
    ] {
        if let Some(pass) = pass {
            clears.push(clear);
            clears.extend(pass.resolve.iter().map(|_| clear));
        }
    }
    clears
}

impl Renderer {
    /// Records and submits a frame of `p` in frame-in-flight `slot` (its attachments, command
    /// buffer and uniform blocks), without waiting. The slot must be idle.
    pub(super) fn submit_frame(&mut self, p: &Prepared, slot: usize, options: DrawOptions) -> Result<Instant> {
        let pass_key = frame_pass(p, options);
        super::plan::check_frame(pass_key, options, &self.device)?;
        let single = p.pass.samples == vk::SampleCountFlags::TYPE_1;
        let depth_read = options.coverage || options.depth && single;
        // This frame's cull decisions pick the mesh pipelines; one not needed before (the
        // camera moved inside a mesh, say) is created now.
        let kind_of = |d: &DrawItem| match d.kind {
            PipelineKind::Mesh(m) => PipelineKind::Mesh(MeshPipeline {
                cull: p.culls[slot][d.object].cull,
                orthographic: p.orthographic[slot],
                ..m
            }),
            k => k,
        };
        for d in &p.draws {
            self.cache.ensure_pipeline(kind_of(d), pass_key)?;
        }
        self.cache.ensure_pass(pass_key)?;
        let render_pass = (self.cache.pass(pass_key)).ok_or(Error::Internal("no render pass for the frame".into()))?;
        self.slots[slot].ensure_target(&self.device, render_pass, p.extent, pass_key, depth_read)?;
        let (commands, t) = self.slots[slot].parts(p.extent, pass_key);
        let (Some(t), Some(pass)) = (t, self.cache.pass(pass_key)) else {
            return Err(Error::Internal("no render target for the prepared pass".into()));
        };
        let mut draws = Vec::with_capacity(p.draws.len());
        for d in p.draws.iter().filter(|_| !options.clear_only) {
            let pipeline = (self.cache.pipeline(kind_of(d), pass_key))
                .ok_or(Error::Internal("a scene prepared by another renderer".into()))?;
            let (sets, uniform_offset) = p.sets[d.object];
            let m = &p.meshes[d.mesh];
            draws.push(RecordedDraw {
                pipeline,
                layout: self.cache.pipeline_layout(d.kind.layout()),
                set: sets[slot][d.kind.layout()],
                uniform_offset,
                vertices: &m.vertices,
                indices: m.indices.as_ref(),
                count: m.count,
                line_width: d.line_width,
            });
        }
        let extra_clears = extra_clears(t);
        commands.record_frame(&FrameRecording {
            render_pass: pass,
            framebuffer: &t.framebuffer,
            extent: p.extent,
            clear: p.clear,
            color: t.resolve.as_ref().unwrap_or(&t.color),
            attachments: [Some(&t.color), Some(&t.depth), t.resolve.as_ref()]
                .into_iter()
                .flatten()
                .collect(),
            extra_clears,
            extras: [&t.normal, &t.id, &t.depth_bits]
                .into_iter()
                .flatten()
                .map(|o| (o.read(), &o.readback))
                .collect(),
            readback: t.readback.as_ref(),
            uniforms: &p.uniforms[slot],
            depth: if depth_read {
                t.depth_readback.as_ref().map(|b| (&t.depth, b))
            } else {
                None
            },
            draws,
        })?;
        let started = Instant::now();
        commands.submit()?;
        Ok(started)
    }

    /// Waits for the frame in `slot` (submitted at `started`) and reads it back.
    pub(super) fn collect_frame(
        &mut self,
        p: &Prepared,
        slot: usize,
        options: DrawOptions,
        started: Instant,
    ) -> Result<Frame> {
        self.slots[slot].wait()?;
        let gpu_wall = started.elapsed();
        let gpu_time = self.slots[slot].commands().frame_gpu_time()?;
        let Some(t) = self.slots[slot].target(p.extent, frame_pass(p, options)) else {
            return Err(Error::Internal("no render target for the prepared pass".into()));
        };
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
            None => t
                .color
                .read_pixels(super::target::format_bytes(p.pass.format) as usize)?
                .ok_or(Error::Internal(
                    "an in-place readback of an image the host cannot see".into(),
                ))?,
        };
        let (rgba, float) = decode(bytes, p.pass.format);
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
            width: p.extent.width,
            height: p.extent.height,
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
}
