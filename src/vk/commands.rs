//! The command buffer of a frame in flight: recording a frame, uploading a texture, submitting,
//! waiting, and the frame's GPU time.

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use super::handles::{CommandPool, Fence, Framebuffer, Pipeline, PipelineLayout, QueryPool, RenderPass};
use super::in_flight::Submissions;
use super::memory::{Buffer, Image};
use crate::{Error, Result};

/// One command pool, one primary command buffer and one fence: record, submit, wait. Every
/// buffer and image a recording uses is stamped with the submission that uses it, so host
/// access to it waits for that submission (see `in_flight`); dropping waits for the last.
pub struct Commands {
    // Field order is drop order: the buffer is freed with its pool.
    /// Two timestamps around each frame, when the queue has valid timestamp bits.
    timestamps: Option<QueryPool>,
    submissions: Arc<Submissions>,
    pool: CommandPool,
    cmd: vk::CommandBuffer,
    device: Arc<Device>,
}

/// The draws of a frame, as the renderer hands them to [`Commands::record_frame`].
pub struct FrameRecording<'a> {
    /// The pass to begin.
    pub render_pass: &'a RenderPass,
    /// Its framebuffer.
    pub framebuffer: &'a Framebuffer,
    /// Output size.
    pub extent: vk::Extent2D,
    /// Clear colour (linear).
    pub clear: [f32; 4],
    /// Colour image to copy out after the pass.
    pub color: &'a Image,
    /// Every attachment of the framebuffer.
    pub attachments: Vec<&'a Image>,
    /// Where the pixels are copied; `None` when the host reads `color` in place.
    pub readback: Option<&'a Buffer>,
    /// The uniform buffer the draws' descriptor sets read.
    pub uniforms: &'a Buffer,
    /// The depth attachment and a buffer to copy it into, when coverage is wanted.
    pub depth: Option<(&'a Image, &'a Buffer)>,
    /// The clear values of the attachments after colour and depth, in attachment order (a
    /// resolve attachment's is not used).
    pub extra_clears: Vec<vk::ClearValue>,
    /// The output passes' images (single-sample, in TRANSFER_SRC_OPTIMAL after the pass),
    /// each copied into its buffer after the pass.
    pub extras: Vec<(&'a Image, &'a Buffer)>,
    /// The draws, in order.
    pub draws: Vec<RecordedDraw<'a>>,
    /// The shadow pass, drawn before the frame's, where the scene has shadows.
    pub shadows: Option<ShadowRecording<'a>>,
}

/// The shadow pass of a frame: every caster into every light view's tile of the atlas.
pub struct ShadowRecording<'a> {
    /// The depth-only pass.
    pub render_pass: &'a RenderPass,
    /// Its framebuffer over `atlas`.
    pub framebuffer: &'a Framebuffer,
    /// The atlas, sampled by the frame's fragments after the pass.
    pub atlas: &'a Image,
    /// The light views' uniform block the frame's fragments read.
    pub uniforms: &'a Buffer,
    /// The atlas's size.
    pub extent: vk::Extent2D,
    /// Per light view: its tile, and its draws.
    pub views: Vec<(vk::Rect2D, Vec<ShadowDraw<'a>>)>,
    /// Whether the pass is drawn: false where the atlas already holds these views (it is
    /// then only read).
    pub redraw: bool,
}

/// One caster in one light view.
pub struct ShadowDraw<'a> {
    /// The pipeline for its vertex stride.
    pub pipeline: &'a Pipeline,
    /// Its layout (the push constants).
    pub layout: &'a PipelineLayout,
    /// Object → the view's clip space.
    pub matrix: [f32; 16],
    /// Vertex buffer (binding 0, the position first).
    pub vertices: &'a Buffer,
    /// Index buffer (u32).
    pub indices: &'a Buffer,
    /// Indices to draw.
    pub count: u32,
}

/// One draw call of a frame.
pub struct RecordedDraw<'a> {
    /// The pipeline.
    pub pipeline: &'a Pipeline,
    /// The pipeline's layout.
    pub layout: &'a PipelineLayout,
    /// Its descriptor set, bound with `uniform_offset` as the dynamic offset.
    pub set: vk::DescriptorSet,
    /// Dynamic offset into the uniform buffer.
    pub uniform_offset: u32,
    /// Vertex buffer (binding 0).
    pub vertices: &'a Buffer,
    /// Index buffer (u32), or none for a non-indexed draw.
    pub indices: Option<&'a Buffer>,
    /// Vertices or indices to draw.
    pub count: u32,
    /// Line width for line pipelines.
    pub line_width: Option<f32>,
    /// The frame's shadow set (set 1), for a pipeline that samples the shadow atlas.
    pub shadow_set: Option<vk::DescriptorSet>,
}

impl Commands {
    /// Creates the pool, its one command buffer and the fence. The pool, not the buffer, is
    /// reset before each recording (what Best Practices asks of a pool with one buffer).
    pub fn new(device: &Arc<Device>) -> Result<Commands> {
        let info = vk::CommandPoolCreateInfo::default().queue_family_index(device.queue_family);
        // SAFETY: plain creation.
        let raw = unsafe { device.raw.create_command_pool(&info, None) }.map_err(Error::vk("vkCreateCommandPool"))?;
        let pool = CommandPool::from_raw(device, raw, "command pool");
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool.raw)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool is live.
        let cmd =
            unsafe { device.raw.allocate_command_buffers(&alloc) }.map_err(Error::vk("vkAllocateCommandBuffers"))?;
        let cmd = cmd.into_iter().next().ok_or(Error::Vulkan {
            call: "vkAllocateCommandBuffers",
            result: vk::Result::ERROR_UNKNOWN,
        })?;
        let fence = Fence::new(device, "frame fence")?;
        let timestamps = if device.timestamp_bits > 0 {
            let info = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::TIMESTAMP)
                .query_count(2);
            // SAFETY: plain creation.
            let raw = unsafe { device.raw.create_query_pool(&info, None) }.map_err(Error::vk("vkCreateQueryPool"))?;
            Some(QueryPool::from_raw(device, raw, "frame timestamps"))
        } else {
            None
        };
        Ok(Commands {
            timestamps,
            submissions: Arc::new(Submissions::new(fence)),
            pool,
            cmd,
            device: device.clone(),
        })
    }

    /// Records a whole frame: clear, draws, copy to the readback buffer, host barrier.
    pub fn record_frame(&mut self, f: &FrameRecording) -> Result<()> {
        self.begin()?;
        let (by, n) = (&self.submissions, self.submissions.next());
        for image in &f.attachments {
            image.last_use.stamp(by, n);
        }
        f.uniforms.last_use.stamp(by, n);
        for b in [f.readback, f.depth.map(|d| d.1)].into_iter().flatten() {
            b.last_use.stamp(by, n);
        }
        for (image, b) in &f.extras {
            image.last_use.stamp(by, n);
            b.last_use.stamp(by, n);
        }
        for draw in &f.draws {
            draw.vertices.last_use.stamp(by, n);
            if let Some(ib) = draw.indices {
                ib.last_use.stamp(by, n);
            }
        }
        if let Some(s) = &f.shadows {
            s.atlas.last_use.stamp(by, n);
            s.uniforms.last_use.stamp(by, n);
            for draw in s.views.iter().flat_map(|v| &v.1) {
                draw.vertices.last_use.stamp(by, n);
                draw.indices.last_use.stamp(by, n);
            }
        }
        let (d, cmd) = (&self.device.raw, self.cmd);
        if let Some(q) = &self.timestamps {
            // SAFETY: recording; the pool is live and has two queries.
            unsafe {
                d.cmd_reset_query_pool(cmd, q.raw, 0, 2);
                d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, q.raw, 0);
            }
        }
        match &f.shadows {
            Some(s) if s.redraw => {
                self.shadow_pass(s);
                self.device
                    .shadow_passes
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            // The atlas an earlier submission drew: its depth writes made visible to this
            // frame's fragment reads (the shadow pass's own dependency is not recorded).
            Some(_) => {
                let barrier = vk::MemoryBarrier::default()
                    .src_access_mask(vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE)
                    .dst_access_mask(vk::AccessFlags::SHADER_READ);
                let tests = vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
                // SAFETY: recording, outside any render pass; a global memory barrier only.
                unsafe {
                    d.cmd_pipeline_barrier(
                        cmd,
                        tests,
                        vk::PipelineStageFlags::FRAGMENT_SHADER,
                        vk::DependencyFlags::empty(),
                        &[barrier],
                        &[],
                        &[],
                    )
                };
            }
            None => {}
        }
        self.begin_pass(f);
        let mut bound = vk::Pipeline::null();
        for draw in &f.draws {
            self.draw(draw, draw.pipeline.raw != bound);
            bound = draw.pipeline.raw;
        }
        // SAFETY: recording, inside the pass begun above.
        unsafe { d.cmd_end_render_pass(cmd) };
        self.copy_to_host(f);
        if let Some(q) = &self.timestamps {
            // SAFETY: recording; query 1 of the live pool.
            unsafe { d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, q.raw, 1) };
        }
        self.end()
    }

    /// Waits for the last submission, resets the pool (and so its one buffer) and begins a
    /// one-time recording.
    fn begin(&self) -> Result<()> {
        self.submissions.wait_all()?;
        let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: the command buffer is not pending: its last submission was waited above.
        unsafe {
            self.device
                .raw
                .reset_command_pool(self.pool.raw, vk::CommandPoolResetFlags::empty())
                .map_err(Error::vk("vkResetCommandPool"))?;
            self.device
                .raw
                .begin_command_buffer(self.cmd, &begin)
                .map_err(Error::vk("vkBeginCommandBuffer"))
        }
    }

    /// Ends the recording.
    fn end(&self) -> Result<()> {
        // SAFETY: the buffer is recording, outside any render pass.
        unsafe { self.device.raw.end_command_buffer(self.cmd) }.map_err(Error::vk("vkEndCommandBuffer"))
    }

    /// The shadow pass: the atlas cleared to the far plane, then per view its tile as the
    /// viewport and scissor, each caster drawn with its matrix.
    fn shadow_pass(&self, s: &ShadowRecording) {
        let clears = [vk::ClearValue {
            depth_stencil: vk::ClearDepthStencilValue { depth: 1.0, stencil: 0 },
        }];
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(s.render_pass.raw)
            .framebuffer(s.framebuffer.raw)
            .render_area(vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: s.extent,
            })
            .clear_values(&clears);
        let (d, cmd) = (&self.device.raw, self.cmd);
        // SAFETY: recording, outside a pass; every handle lives until the submit completes,
        // and each pipeline was made for this pass with a 64-byte vertex push constant range.
        unsafe {
            d.cmd_begin_render_pass(cmd, &begin, vk::SubpassContents::INLINE);
            let mut bound = vk::Pipeline::null();
            for (tile, draws) in &s.views {
                let viewport = vk::Viewport {
                    x: tile.offset.x as f32,
                    y: tile.offset.y as f32,
                    width: tile.extent.width as f32,
                    height: tile.extent.height as f32,
                    min_depth: 0.0,
                    max_depth: 1.0,
                };
                d.cmd_set_viewport(cmd, 0, &[viewport]);
                d.cmd_set_scissor(cmd, 0, &[*tile]);
                for draw in draws {
                    if draw.pipeline.raw != bound {
                        d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, draw.pipeline.raw);
                        bound = draw.pipeline.raw;
                    }
                    d.cmd_push_constants(
                        cmd,
                        draw.layout.raw,
                        vk::ShaderStageFlags::VERTEX,
                        0,
                        bytemuck::cast_slice(&draw.matrix),
                    );
                    d.cmd_bind_vertex_buffers(cmd, 0, &[draw.vertices.raw], &[0]);
                    d.cmd_bind_index_buffer(cmd, draw.indices.raw, 0, vk::IndexType::UINT32);
                    d.cmd_draw_indexed(cmd, draw.count, 1, 0, 0, 0);
                }
            }
            d.cmd_end_render_pass(cmd);
        }
    }

    /// Begins `f`'s pass, clearing colour to `f.clear` and depth to the far plane, with the
    /// viewport and scissor over the whole extent.
    fn begin_pass(&self, f: &FrameRecording) {
        let mut clears = vec![
            vk::ClearValue {
                color: vk::ClearColorValue { float32: f.clear },
            },
            // Reversed-Z: the far plane is 0.
            vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 },
            },
        ];
        clears.extend(&f.extra_clears);
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: f.extent,
        };
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(f.render_pass.raw)
            .framebuffer(f.framebuffer.raw)
            .render_area(area)
            .clear_values(&clears);
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: f.extent.width as f32,
            height: f.extent.height as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        let (d, cmd) = (&self.device.raw, self.cmd);
        // SAFETY: recording, outside a pass; the pass and framebuffer are live and compatible.
        unsafe {
            d.cmd_begin_render_pass(cmd, &begin, vk::SubpassContents::INLINE);
            d.cmd_set_viewport(cmd, 0, &[viewport]);
            d.cmd_set_scissor(cmd, 0, &[area]);
        }
    }

    /// One draw: its pipeline (unless `bind` is false: it is bound already), line width,
    /// uniform set and buffers.
    fn draw(&self, draw: &RecordedDraw, bind: bool) {
        let (d, cmd) = (&self.device.raw, self.cmd);
        // SAFETY: recording, inside the pass; every handle in `draw` is live until the submit
        // completes, and the pipeline was made for this pass and the set's layout.
        unsafe {
            if bind {
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, draw.pipeline.raw);
            }
            if let Some(w) = draw.line_width {
                d.cmd_set_line_width(cmd, w);
            }
            let sets = [draw.set, draw.shadow_set.unwrap_or_default()];
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                draw.layout.raw,
                0,
                &sets[..1 + draw.shadow_set.is_some() as usize],
                &[draw.uniform_offset],
            );
            d.cmd_bind_vertex_buffers(cmd, 0, &[draw.vertices.raw], &[0]);
            match draw.indices {
                Some(ib) => {
                    d.cmd_bind_index_buffer(cmd, ib.raw, 0, vk::IndexType::UINT32);
                    d.cmd_draw_indexed(cmd, draw.count, 1, 0, 0, 0);
                }
                None => d.cmd_draw(cmd, draw.count, 1, 0, 0),
            }
        }
    }

    /// After the pass: copies colour (and depth, for coverage) into their readback buffers and
    /// makes the copies visible to the host.
    fn copy_to_host(&self, f: &FrameRecording) {
        let (d, cmd) = (&self.device.raw, self.cmd);
        let to_host = |buffer: &Buffer| {
            vk::BufferMemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                .dst_access_mask(vk::AccessFlags::HOST_READ)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .buffer(buffer.raw)
                .offset(0)
                .size(vk::WHOLE_SIZE)
        };
        let copies = [
            f.readback.map(|b| (f.color, b, vk::ImageAspectFlags::COLOR)),
            f.depth.map(|(image, b)| (image, b, vk::ImageAspectFlags::DEPTH)),
        ];
        let extras = f
            .extras
            .iter()
            .map(|&(image, b)| (image, b, vk::ImageAspectFlags::COLOR));
        let mut barriers = Vec::new();
        for (image, buffer, aspect) in copies.into_iter().flatten().chain(extras) {
            let region = copy_region(f.extent, aspect);
            // SAFETY: recording, outside the pass, which left both attachments in
            // TRANSFER_SRC_OPTIMAL; the buffer holds the whole extent.
            unsafe {
                d.cmd_copy_image_to_buffer(
                    cmd,
                    image.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    buffer.raw,
                    &[region],
                )
            };
            barriers.push(to_host(buffer));
        }
        if !barriers.is_empty() {
            // SAFETY: recording, outside the pass; the barriers name live buffers.
            unsafe {
                d.cmd_pipeline_barrier(
                    cmd,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::PipelineStageFlags::HOST,
                    vk::DependencyFlags::empty(),
                    &[],
                    &barriers,
                    &[],
                )
            };
        }
    }

    /// Begins recording a batch of uploads: [`Commands::copy_buffer`] and
    /// [`Commands::copy_image`] calls, then [`Commands::finish_uploads`], one submission for
    /// them all.
    pub fn begin_uploads(&mut self) -> Result<()> {
        self.begin()
    }

    /// Records a copy of `dst.size()` bytes from `staging` at `offset` into `dst`.
    pub fn copy_buffer(&mut self, staging: &Buffer, offset: u64, dst: &Buffer) -> Result<()> {
        if offset.checked_add(dst.size()).is_none_or(|end| end > staging.size()) {
            return Err(Error::Internal("a staged copy beyond its staging buffer".into()));
        }
        let region = vk::BufferCopy::default().src_offset(offset).size(dst.size());
        // SAFETY: recording (begin_uploads); both buffers are live, the region lies inside both.
        unsafe {
            self.device
                .raw
                .cmd_copy_buffer(self.cmd, staging.raw, dst.raw, &[region])
        };
        Ok(())
    }

    /// Makes every copy recorded visible to vertex input, index reads and fragment shaders,
    /// submits the batch and waits for it.
    pub fn finish_uploads(&mut self) -> Result<()> {
        let barrier = vk::MemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(vk::AccessFlags::VERTEX_ATTRIBUTE_READ | vk::AccessFlags::INDEX_READ);
        // SAFETY: recording (begin_uploads), outside any render pass.
        unsafe {
            self.device.raw.cmd_pipeline_barrier(
                self.cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::VERTEX_INPUT,
                vk::DependencyFlags::empty(),
                &[barrier],
                &[],
                &[],
            );
        }
        self.end()?;
        self.submit_and_wait()
    }

    /// Records a copy of `staging` (tightly packed RGBA8, level after level: `levels` gives
    /// each one's byte offset in `staging` and size, level 0 first) into `image`, leaving
    /// every level in SHADER_READ_ONLY_OPTIMAL for fragment shaders.
    pub fn copy_image(&mut self, staging: &Buffer, image: &Image, levels: &[(u64, vk::Extent2D)]) -> Result<()> {
        let (d, cmd) = (&self.device.raw, self.cmd);
        // One layout transition with its stages: the copy waits for nothing, the fragment
        // shaders wait for the copy.
        let transition = |old, new, src_access, dst_access, src_stage, dst_stage| {
            let barrier = vk::ImageMemoryBarrier::default()
                .old_layout(old)
                .new_layout(new)
                .src_access_mask(src_access)
                .dst_access_mask(dst_access)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .image(image.raw)
                .subresource_range(vk::ImageSubresourceRange {
                    level_count: levels.len() as u32,
                    ..super::memory::subresource_range(vk::ImageAspectFlags::COLOR)
                });
            // SAFETY: recording; the image is live.
            unsafe {
                d.cmd_pipeline_barrier(
                    cmd,
                    src_stage,
                    dst_stage,
                    vk::DependencyFlags::empty(),
                    &[],
                    &[],
                    &[barrier],
                )
            }
        };
        transition(
            vk::ImageLayout::UNDEFINED,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            vk::AccessFlags::empty(),
            vk::AccessFlags::TRANSFER_WRITE,
            vk::PipelineStageFlags::TOP_OF_PIPE,
            vk::PipelineStageFlags::TRANSFER,
        );
        let regions: Vec<vk::BufferImageCopy> = (levels.iter().enumerate())
            .map(|(level, &(offset, extent))| {
                let mut r = copy_region(extent, vk::ImageAspectFlags::COLOR).buffer_offset(offset);
                r.image_subresource.mip_level = level as u32;
                r
            })
            .collect();
        // SAFETY: recording; buffer and image are live, the image is in TRANSFER_DST_OPTIMAL,
        // and each region lies inside both (the caller sized `staging` for `levels`, and the
        // image has that many levels).
        unsafe {
            d.cmd_copy_buffer_to_image(
                cmd,
                staging.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &regions,
            )
        };
        transition(
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            vk::AccessFlags::TRANSFER_WRITE,
            vk::AccessFlags::SHADER_READ,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::FRAGMENT_SHADER,
        );
        Ok(())
    }

    /// The device time between the last recorded frame's first and last command, from GPU
    /// timestamps, when the queue has them. Call after [`Commands::submit_and_wait`].
    pub fn frame_gpu_time(&self) -> Result<Option<std::time::Duration>> {
        let Some(q) = &self.timestamps else { return Ok(None) };
        let mut ticks = [0u64; 2];
        // SAFETY: both queries were written by the fence-waited submission.
        unsafe {
            self.device.raw.get_query_pool_results(
                q.raw,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .map_err(Error::vk("vkGetQueryPoolResults"))?;
        let bits = self.device.timestamp_bits;
        let mask = if bits >= 64 { u64::MAX } else { (1u64 << bits) - 1 };
        let delta = ticks[1].wrapping_sub(ticks[0]) & mask;
        let ns = delta as f64 * self.device.limits.timestamp_period as f64;
        Ok(Some(std::time::Duration::from_nanos(ns as u64)))
    }

    /// Submits the recorded buffer and waits for it to finish.
    pub fn submit_and_wait(&self) -> Result<()> {
        self.submit()?;
        self.wait()
    }

    /// Waits for the last submission to finish (and resets the fence for the next).
    pub fn wait(&self) -> Result<()> {
        self.submissions.wait_all()
    }

    /// Submits the recorded buffer without waiting; [`Commands::wait`] before recording again.
    pub fn submit(&self) -> Result<()> {
        let cmds = [self.cmd];
        let submit = vk::SubmitInfo::default().command_buffers(&cmds);
        // SAFETY: the buffer was recorded; the queue is used by this thread only.
        unsafe {
            self.device
                .raw
                .queue_submit(self.device.queue, &[submit], self.submissions.fence().raw)
        }
        .map_err(Error::vk("vkQueueSubmit"))?;
        self.device.count(vk::ObjectType::QUEUE);
        self.submissions.submitted();
        Ok(())
    }
}

impl Drop for Commands {
    fn drop(&mut self) {
        // The pool and its buffer may not be freed while a submission is pending; the error,
        // if any, was the submission's to report.
        let _ = self.submissions.wait_all();
    }
}

/// The copy region of a whole single-layer image of `extent`, one aspect, tightly packed.
fn copy_region(extent: vk::Extent2D, aspect: vk::ImageAspectFlags) -> vk::BufferImageCopy {
    vk::BufferImageCopy::default()
        .image_subresource(vk::ImageSubresourceLayers {
            aspect_mask: aspect,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        })
        .image_extent(vk::Extent3D {
            width: extent.width,
            height: extent.height,
            depth: 1,
        })
}
