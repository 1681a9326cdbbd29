//! The renderer: turn a [`Scene`] into GPU buffers once ([`Renderer::prepare`]), then draw and
//! read back as often as wanted ([`Renderer::draw`]), one frame or a sequence.
//!
//! The renderer owns the device, a frame slot per frame in flight ([`FRAMES_IN_FLIGHT`]: its
//! command buffer, fence and the attachments of its last two output sizes), a command buffer
//! for uploads, and the pipeline cache: layouts, one render pass per (colour format, sample
//! count, host readback, output passes), one pipeline per full key (shading, lights, vertex
//! format, cull mode, projection, pass), each created the first time a plan needs it. A [`Prepared`] scene owns its
//! vertex, index and uniform buffers, and what it learnt about each mesh (closed or not,
//! bounds), from which each frame decides, for its camera, which faces it may cull. Nothing is
//! created per frame in `draw` unless the output size, the passes, a cull decision or the
//! projection changed.
//!
//! The rooms:
//! - `program`: what one mode means on the GPU — shader variant, vertex format,
//!   specialization constants, uniform block, colour format; `cache`: the pipeline cache
//!   ([`cache::PipelineCache`] owns modules, layouts, passes, pipelines, samplers);
//! - [`plan`]: everything a render creates, derived once ([`Plan`]: what `--explain` prints);
//!   `prepare`: [`Prepared`], creating exactly what a plan lists, its copies in one staging
//!   submission; `analysis`: what the CPU learns of the meshes first ([`SceneAnalysis`]);
//! - [`calibrate`]: the error budget applied while planning, OBJ levels measured on thumbnails;
//! - `pack`: vertex and edge buffers' contents (flat's provoking vertices, octahedral normals);
//! - `cull`: which faces a frame may skip, and why;
//! - `target`: a frame slot ([`target::FrameSlot`]: its commands, attachments and readback);
//!   `draw`: recording, submitting and reading a frame;
//! - [`sequence`]: frames in flight, output patterns, shards, [`sequence::write_frames`].

mod analysis;
mod cache;
pub mod calibrate;
mod cull;
mod draw;
mod pack;
pub mod plan;
mod prepare;
mod program;
pub mod sequence;
mod target;

pub use analysis::SceneAnalysis;
pub use cull::{Cull, CullChoice, CullReason};
pub use plan::{Plan, PrepareOptions};
pub use prepare::Prepared;
pub(crate) use program::edge_layout;
pub use program::NormalFormat;
pub use target::Readback;

use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;

use crate::scene::Scene;
use crate::vk::{Commands, Device, DeviceSelector, Instance, InstanceDesc, ValidationLog};
use crate::{Error, Frame, Result};
use cache::PipelineCache;
use program::DrawUniforms;
use target::FrameSlot;

/// A sink for one-line progress messages.
pub type Progress = Arc<dyn Fn(&str) + Send + Sync>;

/// Frames a sequence keeps in flight: while one is read back and encoded, the next renders.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// How to create a renderer.
#[derive(Clone, Debug, Default)]
pub struct RendererDesc {
    /// Which physical device.
    pub device: DeviceSelector,
    /// Turn on the validation layer and count its messages.
    pub validation: bool,
}

impl RendererDesc {
    /// The device `ASHADE_DEVICE` names (an index or a name substring; the best one when
    /// unset), with validation when `ASHADE_VALIDATION=1`. The tests' renderers and the
    /// binary's (unless `--device` is given) come from here.
    pub fn from_env() -> RendererDesc {
        RendererDesc {
            device: std::env::var("ASHADE_DEVICE")
                .ok()
                .filter(|d| !d.trim().is_empty())
                .map_or(DeviceSelector::Best, |d| DeviceSelector::parse(d.trim())),
            validation: std::env::var("ASHADE_VALIDATION").is_ok_and(|v| v == "1"),
        }
    }
}

/// What a frame reads back beyond its colour.
#[derive(Clone, Copy, Debug, Default)]
pub struct DrawOptions {
    /// Also read the depth attachment back, as a coverage mask (single-sample frames only).
    pub coverage: bool,
    /// Also read the depth back as it is stored ([`crate::Frame::depth_ndc`]; a multisampled
    /// frame's is one sample's, drawn into an extra attachment).
    pub depth: bool,
    /// Also draw the normal pass ([`crate::Frame::normal`]; multisampled: resolved).
    pub normal: bool,
    /// Also draw the id pass ([`crate::Frame::ids`]; multisampled: one sample's).
    pub id: bool,
    /// Record no draws: the clear, the copy and the readback alone (the frame's fixed cost).
    pub clear_only: bool,
}

/// The offscreen renderer: its device, the pipeline cache, a frame slot per frame in flight,
/// and the command buffer its uploads are recorded in.
pub struct Renderer {
    // Field order is drop order: everything that holds an `Arc<Device>` goes first.
    slots: [FrameSlot; FRAMES_IN_FLIGHT],
    cache: PipelineCache,
    /// What `prepare` records its copies to device-local memory in (one submission each).
    uploads: Commands,
    /// The latest duration of each stage (see [`Renderer::stage_times`]).
    stage_times: Vec<(&'static str, Duration)>,
    /// The levels of detail the error budget simplified (see [`crate::budget::LodCache`]).
    lods: Arc<crate::budget::LodCache>,
    /// Where long work (the budget's thumbnails) says what it is doing.
    progress: Option<Progress>,
    device: Arc<Device>,
    log: Arc<ValidationLog>,
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // Nothing a pending frame uses (framebuffers, pipelines, passes, pools) may go while
        // it runs: wait for every slot first. Errors were the frames' to report.
        for s in &self.slots {
            let _ = s.wait();
        }
        let _ = self.uploads.wait();
    }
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
        Ok(Renderer {
            slots: [FrameSlot::new(&device)?, FrameSlot::new(&device)?],
            cache: PipelineCache::new(&device)?,
            uploads: Commands::new(&device)?,
            lods: Default::default(),
            progress: None,
            stage_times: vec![
                ("instance", instance_time),
                ("device", started.elapsed() - instance_time),
            ],
            device,
            log,
        })
    }

    /// How long each stage of the renderer's work took the last time it ran: `instance`,
    /// `device` (with the long-lived objects), `budget thumbnails`, `plan` (adjacency and
    /// packing), `pipelines`, `upload`, `frame on the device` and `readback`.
    pub fn stage_times(&self) -> &[(&'static str, Duration)] {
        &self.stage_times
    }

    /// Says each step of long work (the error budget's thumbnails) to `progress`; `None`:
    /// silence (the default).
    pub fn set_progress(&mut self, progress: Option<Progress>) {
        self.progress = progress;
    }

    pub(crate) fn progress(&self) -> Option<Progress> {
        self.progress.clone()
    }

    /// The levels of detail this renderer's budgets have simplified, kept for the next.
    pub(crate) fn lod_cache(&self) -> Arc<crate::budget::LodCache> {
        self.lods.clone()
    }

    pub(crate) fn record_stage(&mut self, stage: &'static str, took: Duration) {
        match self.stage_times.iter_mut().find(|(s, _)| *s == stage) {
            Some(entry) => entry.1 = took,
            None => self.stage_times.push((stage, took)),
        }
    }

    /// The device in use.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// A weak handle on the device: it stops upgrading once the renderer and everything made
    /// from it (a [`Prepared`] holds the device) are dropped and the device destroyed — for a
    /// check that must read the validation log after the layer's leak reports.
    pub fn device_watch(&self) -> std::sync::Weak<Device> {
        Arc::downgrade(&self.device)
    }

    /// Validation counters; stay readable after the renderer is dropped, and then include
    /// what the layer reported while the device was destroyed (leaks).
    pub fn validation_log(&self) -> Arc<ValidationLog> {
        self.log.clone()
    }

    /// Re-writes the uniforms of a prepared scene from `scene` — camera, lights, transforms
    /// and material numbers — without uploading meshes again or creating anything: what an
    /// animation or a turntable changes between frames. `scene` must have the objects `p` was
    /// prepared from (same count, same meshes and modes).
    pub fn update(&mut self, p: &mut Prepared, scene: &Scene) -> Result<()> {
        Self::check_update(p, scene)?;
        for slot in 0..FRAMES_IN_FLIGHT {
            Self::write_uniforms(p, slot, scene)?;
        }
        Ok(())
    }

    /// What `update` and each frame of a sequence require of a new `scene` for `p`: valid
    /// numbers, the same objects and the same output size. The vertices are `p`'s, checked
    /// when it was prepared.
    fn check_update(p: &Prepared, scene: &Scene) -> Result<()> {
        scene.validate_with(false)?;
        if scene.objects.len() != p.sets.len() || (scene.size.0, scene.size.1) != (p.extent.width, p.extent.height) {
            return Err(Error::Scene {
                path: None,
                message: "update: the scene differs from the one prepared (objects or size); prepare it instead".into(),
            });
        }
        Ok(())
    }

    /// Writes slot `slot`'s uniform blocks from `scene`, and decides for its camera what each
    /// object's frame culls.
    fn write_uniforms(p: &mut Prepared, slot: usize, scene: &Scene) -> Result<()> {
        let aspect = scene.aspect();
        p.orthographic[slot] = scene.camera.ortho.is_some();
        p.culls[slot].clear();
        for (k, object) in scene.objects.iter().enumerate() {
            let u = DrawUniforms::new(scene, object, k)?;
            p.uniforms[slot].write(p.uniform_stride * k as u64, bytemuck::bytes_of(&u))?;
            let choice = cull::choose(object, p.facts[k].as_ref(), &scene.camera, aspect);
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
        self.cache.created()
    }

    /// Renders `scene` once: prepare + draw.
    pub fn render(&mut self, scene: &Scene) -> Result<Frame> {
        let prepared = self.prepare(scene)?;
        self.draw(&prepared)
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_renderer_dropped_with_frames_in_flight_waits_for_them() {
        let desc = RendererDesc {
            validation: true,
            ..RendererDesc::from_env()
        };
        let mut r = Renderer::new(&desc).expect("a Vulkan device with the validation layer (make test)");
        let log = r.validation_log();
        let mut scene = Scene::lecture_sphere(64).expect("the canonical scene");
        scene.size = (256, 256);
        let p = r.prepare(&scene).expect("prepared");
        // Both slots in flight, as in a sequence, then everything dropped without a wait:
        // the scene first (its buffers, descriptor pool and sets), then the renderer.
        for slot in 0..FRAMES_IN_FLIGHT {
            r.submit_frame(&p, slot, DrawOptions::default()).expect("submitted");
        }
        drop(p);
        drop(r);
        assert!(log.errors() + log.warnings() == 0, "validation: {:?}", log.messages());
    }
}
