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
//! The rooms, each type the one owner of its fields (the plain records handed between them,
//! a plan's items and the target specs, are values):
//! - `program`: what one mode means on the GPU — shader variant, vertex format,
//!   specialization constants, uniform block, colour format; `cache`: the pipeline cache
//!   ([`cache::PipelineCache`] owns modules, layouts, passes, pipelines, samplers);
//! - [`plan`]: everything a render creates, derived once ([`Plan`]: what `--explain` prints);
//!   `analysis`: what the CPU learns of the meshes first ([`SceneAnalysis`]);
//! - [`calibrate`]: the error budget applied while planning, OBJ levels measured on thumbnails;
//! - `pack`: vertex and edge buffers' contents (flat's provoking vertices, octahedral normals);
//! - `upload`: the uploader ([`upload::Uploader`]: a plan's meshes and textures, the staged
//!   copies in one submission); `prepare`: [`Prepared`], a scene on the GPU, and per frame
//!   slot its uniforms and cull decisions; `cull`: which faces a frame may skip, and why;
//! - `target`: a frame slot ([`target::FrameSlot`]: its commands, attachments, recording and
//!   readback); this file: the [`Renderer`] that holds them, and a frame's steps;
//! - [`sequence`]: frames in flight, output patterns, shards, [`sequence::write_frames`].

mod analysis;
mod cache;
pub mod calibrate;
mod cull;
mod pack;
pub mod plan;
mod prepare;
mod program;
pub mod sequence;
mod shadow;
mod target;
mod upload;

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
use crate::vk::{Device, DeviceSelector, Instance, InstanceDesc, ValidationLog};
use crate::{Error, Frame, Result};
use cache::PipelineCache;
use target::{FrameSlot, SlotFrame};
use upload::Uploader;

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
/// and the uploader.
pub struct Renderer {
    // Field order is drop order: everything that holds an `Arc<Device>` goes first.
    slots: [FrameSlot; FRAMES_IN_FLIGHT],
    cache: PipelineCache,
    uploader: Uploader,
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
        let _ = self.uploader.wait();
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
            uploader: Uploader::new(&device)?,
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
        let budget = calibrate::apply_budget(self, &mut scene, options.budget)?;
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
        self.record_stage("pipelines", started.elapsed());
        let started = Instant::now();
        let prepared = Prepared::create(&self.device, &mut self.cache, &mut self.uploader, plan)?;
        self.record_stage("upload", started.elapsed());
        Ok(prepared)
    }

    /// Re-writes the uniforms of a prepared scene from `scene` — camera, lights, transforms
    /// and material numbers — without uploading meshes again or creating anything: what an
    /// animation or a turntable changes between frames. `scene` must have the objects `p` was
    /// prepared from (same count, same meshes and modes).
    pub fn update(&mut self, p: &mut Prepared, scene: &Scene) -> Result<()> {
        p.check_update(scene)?;
        for slot in 0..FRAMES_IN_FLIGHT {
            p.write_uniforms(slot, scene)?;
        }
        Ok(())
    }

    /// Records and submits a frame of `p` in frame-in-flight `slot` (its attachments, command
    /// buffer and uniform blocks), without waiting. The slot must be idle.
    pub(super) fn submit_frame(&mut self, p: &Prepared, slot: usize, options: DrawOptions) -> Result<Instant> {
        let pass_key = plan::frame_pass(p.pass(), options);
        plan::check_frame(pass_key, options, &self.device)?;
        let depth_read = options.coverage || options.depth && pass_key.samples == vk::SampleCountFlags::TYPE_1;
        // This frame's cull decisions pick the mesh pipelines; one not needed before (the
        // camera moved inside a mesh, say) is created now.
        for kind in p.frame_pipelines(slot).chain(p.shadow_pipelines()) {
            self.cache.ensure_pipeline(kind, pass_key)?;
        }
        self.cache.ensure_pass(pass_key)?;
        let render_pass = (self.cache.pass(pass_key)).ok_or(Error::Internal("no render pass for the frame".into()))?;
        self.slots[slot].ensure_target(&self.device, render_pass, p.extent(), pass_key, depth_read)?;
        let frame = SlotFrame {
            render_pass,
            extent: p.extent(),
            clear: p.clear(),
            uniforms: p.uniforms(slot),
            draws: match options.clear_only {
                true => Vec::new(),
                false => p.recorded_draws(slot, pass_key, &self.cache)?,
            },
            shadows: match options.clear_only {
                true => None,
                false => p.shadow_recording(slot, &self.cache)?,
            },
        };
        let drawn = frame.shadows.as_ref().is_some_and(|s| s.redraw);
        let started = self.slots[slot].submit(frame, pass_key, depth_read)?;
        if drawn {
            p.shadows_drawn(slot);
        }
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
        let pass_key = plan::frame_pass(p.pass(), options);
        self.slots[slot].read(p.extent(), pass_key, options, started)
    }

    /// Waits for the frame in `slot`, if one is pending.
    pub(super) fn wait_frame(&self, slot: usize) -> Result<()> {
        self.slots[slot].wait()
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
