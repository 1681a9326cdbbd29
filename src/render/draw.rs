//! One frame: record and submit it in a frame-in-flight slot, wait for it, read it back.

use std::time::Instant;

use ash::vk;

use super::prepare::DrawItem;
use super::program::{bytes_per_pixel, MeshPipeline, PipelineKind};
use super::target::decode;
use super::{DrawOptions, Prepared, Renderer};
use crate::vk::{Buffer, BufferDesc, FrameRecording, MemoryUse, RecordedDraw};
use crate::{Error, Frame, Result};

impl Renderer {
    /// Records and submits a frame of `p` in frame-in-flight `slot` (its attachments, command
    /// buffer and uniform blocks), without waiting. The slot must be idle.
    pub(super) fn submit_frame(&mut self, p: &Prepared, slot: usize, options: DrawOptions) -> Result<Instant> {
        self.ensure_target(slot, p.extent, p.pass)?;
        let depth_read = options.coverage || options.depth;
        if depth_read && p.pass.samples != vk::SampleCountFlags::TYPE_1 {
            return Err(Error::Unsupported(
                "a depth or coverage readback of a multisampled frame (render it at 1 sample)".into(),
            ));
        }
        if depth_read {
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
            return Err(Error::Internal("no render target for the prepared pass".into()));
        };
        let mut draws = Vec::with_capacity(p.draws.len());
        for d in p.draws.iter().filter(|_| !options.clear_only) {
            let pipeline = self
                .pipelines
                .get(&(kind_of(d), p.pass))
                .ok_or(Error::Internal("a scene prepared by another renderer".into()))?;
            let (sets, uniform_offset) = p.sets[d.object];
            let m = &p.meshes[d.mesh];
            draws.push(RecordedDraw {
                pipeline,
                layout: &self.layouts[d.kind.layout()].0,
                set: sets[slot][d.kind.layout()],
                uniform_offset,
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
            attachments: [Some(&t.color), Some(&t.depth), t.resolve.as_ref()]
                .into_iter()
                .flatten()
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
        self.commands[slot].submit()?;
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
        self.commands[slot].wait()?;
        let gpu_wall = started.elapsed();
        let gpu_time = self.commands[slot].frame_gpu_time()?;
        let Some(t) = self.target(slot, p.extent, p.pass) else {
            return Err(Error::Internal("no render target for the prepared pass".into()));
        };
        let depth: Option<Vec<f32>> = match (&t.depth_readback, options.coverage || options.depth) {
            (Some(b), true) => Some(
                b.bytes()?
                    .chunks_exact(4)
                    .map(|d| f32::from_ne_bytes([d[0], d[1], d[2], d[3]]))
                    .collect(),
            ),
            _ => None,
        };
        let covered = (depth.as_ref())
            .filter(|_| options.coverage)
            .map(|d| d.iter().map(|&z| z > 0.0).collect());
        let depth_ndc = depth.filter(|_| options.depth);
        // The pixels, from the readback buffer or, read in place, from the colour image.
        let bytes: Vec<u8> = match &t.readback {
            Some(b) => b.bytes()?.to_vec(),
            None => t
                .color
                .read_pixels(bytes_per_pixel(p.pass.format) as usize)?
                .ok_or(Error::Internal(
                    "an in-place readback of an image the host cannot see".into(),
                ))?,
        };
        let (rgba, float) = decode(bytes, p.pass.format);
        Ok(Frame {
            width: p.extent.width,
            height: p.extent.height,
            rgba,
            gpu_wall,
            gpu_time,
            covered,
            depth_ndc,
            float,
        })
    }
}
