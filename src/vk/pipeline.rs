//! Render pass, graphics pipelines, descriptor objects and the one command buffer.
//!
//! The render pass clears colour and depth, stores colour for readback and leaves it in
//! TRANSFER_SRC_OPTIMAL; its external dependencies order each frame after the previous one's
//! attachment writes and copy, and the copy after this frame's colour writes.

use std::sync::Arc;

use ash::vk;

use super::device::{Device, DEPTH_FORMAT};
use super::handles::{
    CommandPool, DescriptorPool, DescriptorSetLayout, Fence, Framebuffer, Pipeline, PipelineLayout, QueryPool,
    RenderPass, Sampler, ShaderModule,
};
use super::memory::{Buffer, Image};
use crate::{Error, Result};

/// Creates the offscreen render pass for a colour format (+ D32 depth) at `samples` per
/// pixel. With one sample, colour and depth are stored and left in TRANSFER_SRC_OPTIMAL for
/// readback. With several, both multisampled attachments are discarded after the pass and the
/// colour is resolved (box filter, averaging the samples) into a third, single-sample
/// attachment that is read back instead. With `host_read` (one sample, a linear host-visible
/// colour image), colour is left in GENERAL and made visible to the host, which reads it in
/// place.
pub fn create_render_pass(
    device: &Arc<Device>,
    color: vk::Format,
    samples: vk::SampleCountFlags,
    host_read: bool,
) -> Result<RenderPass> {
    let single = samples == vk::SampleCountFlags::TYPE_1;
    let host_read = host_read && single;
    let attachment = |format, samples, store: bool, final_layout| {
        vk::AttachmentDescription::default()
            .format(format)
            .samples(samples)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(if store {
                vk::AttachmentStoreOp::STORE
            } else {
                vk::AttachmentStoreOp::DONT_CARE
            })
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(final_layout)
    };
    let readable = vk::ImageLayout::TRANSFER_SRC_OPTIMAL;
    let mut attachments = if single {
        // Depth is stored so a frame can read coverage back (depth > 0 where a surface is).
        vec![
            attachment(
                color,
                samples,
                true,
                if host_read { vk::ImageLayout::GENERAL } else { readable },
            ),
            attachment(DEPTH_FORMAT, samples, true, readable),
        ]
    } else {
        vec![
            attachment(color, samples, false, vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL),
            attachment(
                DEPTH_FORMAT,
                samples,
                false,
                vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
            ),
        ]
    };
    if !single {
        attachments.push(
            attachment(color, vk::SampleCountFlags::TYPE_1, true, readable).load_op(vk::AttachmentLoadOp::DONT_CARE),
        );
    }
    let color_ref = [vk::AttachmentReference {
        attachment: 0,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let resolve_ref = [vk::AttachmentReference {
        attachment: 2,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let depth_ref = vk::AttachmentReference {
        attachment: 1,
        layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
    };
    let mut subpass = vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&color_ref)
        .depth_stencil_attachment(&depth_ref);
    if !single {
        subpass = subpass.resolve_attachments(&resolve_ref);
    }
    let subpasses = [subpass];
    let fragment_tests = vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
    let dependencies = [
        // The previous frame's attachment writes and colour copy happen before this frame's.
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(
                vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | fragment_tests | vk::PipelineStageFlags::TRANSFER,
            )
            .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | fragment_tests)
            .dst_access_mask(
                vk::AccessFlags::COLOR_ATTACHMENT_WRITE
                    | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ
                    | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
            ),
        // This frame's colour and depth writes happen before the copies to the readback buffers
        // (and, read in place, before the host reads the colour).
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | fragment_tests)
            .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_stage_mask(if host_read {
                vk::PipelineStageFlags::TRANSFER | vk::PipelineStageFlags::HOST
            } else {
                vk::PipelineStageFlags::TRANSFER
            })
            .dst_access_mask(if host_read {
                vk::AccessFlags::TRANSFER_READ | vk::AccessFlags::HOST_READ
            } else {
                vk::AccessFlags::TRANSFER_READ
            }),
    ];
    let info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpasses)
        .dependencies(&dependencies);
    // SAFETY: `info` borrows locals that outlive the call.
    let raw = unsafe { device.raw.create_render_pass(&info, None) }.map_err(Error::vk("vkCreateRenderPass"))?;
    Ok(RenderPass::from_raw(
        device,
        raw,
        &format!("render pass {color:?} {samples:?}"),
    ))
}

impl Framebuffer {
    /// A framebuffer of `color`, `depth` and, for multisampled passes, `resolve`.
    pub fn new(
        device: &Arc<Device>,
        pass: &RenderPass,
        color: &Image,
        depth: &Image,
        resolve: Option<&Image>,
        extent: vk::Extent2D,
    ) -> Result<Framebuffer> {
        let mut views = vec![color.view, depth.view];
        views.extend(resolve.map(|r| r.view));
        let info = vk::FramebufferCreateInfo::default()
            .render_pass(pass.raw)
            .attachments(&views)
            .width(extent.width)
            .height(extent.height)
            .layers(1);
        // SAFETY: the views and pass are live and compatible (same formats and sample count).
        let raw = unsafe { device.raw.create_framebuffer(&info, None) }.map_err(Error::vk("vkCreateFramebuffer"))?;
        Ok(Framebuffer::from_raw(device, raw, "framebuffer"))
    }
}

impl DescriptorSetLayout {
    /// A layout from bindings.
    pub fn new(
        device: &Arc<Device>,
        bindings: &[vk::DescriptorSetLayoutBinding],
        name: &str,
    ) -> Result<DescriptorSetLayout> {
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(bindings);
        // SAFETY: plain creation.
        let raw = unsafe { device.raw.create_descriptor_set_layout(&info, None) }
            .map_err(Error::vk("vkCreateDescriptorSetLayout"))?;
        Ok(DescriptorSetLayout::from_raw(device, raw, name))
    }
}

impl PipelineLayout {
    /// A layout of the given set layouts, no push constants.
    pub fn new(device: &Arc<Device>, sets: &[&DescriptorSetLayout], name: &str) -> Result<PipelineLayout> {
        let raw_sets: Vec<_> = sets.iter().map(|s| s.raw).collect();
        let info = vk::PipelineLayoutCreateInfo::default().set_layouts(&raw_sets);
        // SAFETY: the set layouts are live.
        let raw =
            unsafe { device.raw.create_pipeline_layout(&info, None) }.map_err(Error::vk("vkCreatePipelineLayout"))?;
        Ok(PipelineLayout::from_raw(device, raw, name))
    }
}

impl DescriptorPool {
    /// A pool for `max_sets` sets holding `sizes` descriptors in all.
    pub fn new(
        device: &Arc<Device>,
        max_sets: u32,
        sizes: &[vk::DescriptorPoolSize],
        name: &str,
    ) -> Result<DescriptorPool> {
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(max_sets)
            .pool_sizes(sizes);
        // SAFETY: plain creation.
        let raw =
            unsafe { device.raw.create_descriptor_pool(&info, None) }.map_err(Error::vk("vkCreateDescriptorPool"))?;
        Ok(DescriptorPool::from_raw(device, raw, name))
    }

    /// Allocates one set of `layout` (freed with the pool).
    pub fn allocate(&self, device: &Device, layout: &DescriptorSetLayout) -> Result<vk::DescriptorSet> {
        let layouts = [layout.raw];
        let info = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(self.raw)
            .set_layouts(&layouts);
        // SAFETY: pool and layout are live; the pool was sized for this set.
        let sets =
            unsafe { device.raw.allocate_descriptor_sets(&info) }.map_err(Error::vk("vkAllocateDescriptorSets"))?;
        sets.into_iter().next().ok_or(Error::Vulkan {
            call: "vkAllocateDescriptorSets",
            result: vk::Result::ERROR_UNKNOWN,
        })
    }
}

/// Points binding `binding` of `set` at `range` bytes of `buffer` (a dynamic uniform buffer).
pub(crate) fn write_uniform_descriptor(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    buffer: &Buffer,
    range: u64,
) {
    let info = [vk::DescriptorBufferInfo {
        buffer: buffer.raw,
        offset: 0,
        range,
    }];
    let write = vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(binding)
        .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC)
        .buffer_info(&info);
    // SAFETY: the set is not in use by a pending command buffer (written before recording).
    unsafe { device.raw.update_descriptor_sets(&[write], &[]) };
}

/// Points binding `binding` of `set` at `image` (SHADER_READ_ONLY_OPTIMAL) through `sampler`.
pub(crate) fn write_texture_descriptor(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    image: &Image,
    sampler: &Sampler,
) {
    let info = [vk::DescriptorImageInfo {
        sampler: sampler.raw,
        image_view: image.view,
        image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    }];
    let write = vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(binding)
        .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
        .image_info(&info);
    // SAFETY: the set is not in use by a pending command buffer (written before recording).
    unsafe { device.raw.update_descriptor_sets(&[write], &[]) };
}

/// Interleaved vertex attributes: (location, format, byte offset) and the stride.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VertexLayout {
    /// Bytes per vertex.
    pub stride: u32,
    /// (shader location, format, offset) for each attribute.
    pub attributes: Vec<(u32, vk::Format, u32)>,
}

/// Everything a graphics pipeline is made of.
pub struct GraphicsPipelineDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// Vertex stage.
    pub vertex: &'a ShaderModule,
    /// Fragment stage.
    pub fragment: &'a ShaderModule,
    /// (constant_id, value) for both stages.
    pub spec_constants: &'a [(u32, i32)],
    /// Vertex input.
    pub layout: &'a VertexLayout,
    /// Resources.
    pub pipeline_layout: &'a PipelineLayout,
    /// The pass it is drawn in.
    pub render_pass: &'a RenderPass,
    /// Lines instead of triangles: topology LINE_LIST, depth test GREATER_OR_EQUAL without
    /// depth writes (drawn over the surfaces), dynamic line width.
    pub lines: bool,
    /// Which faces to cull (front faces are counter-clockwise); ignored for lines.
    pub cull: vk::CullModeFlags,
    /// Samples per pixel (the render pass's).
    pub samples: vk::SampleCountFlags,
}

/// Creates a pipeline with reversed-Z depth, `desc.cull`, and dynamic viewport and scissor
/// (and line width for lines). Triangles test GREATER and write depth.
pub fn create_graphics_pipeline(device: &Arc<Device>, desc: &GraphicsPipelineDesc) -> Result<Pipeline> {
    let data: Vec<u8> = desc.spec_constants.iter().flat_map(|(_, v)| v.to_ne_bytes()).collect();
    let entries: Vec<vk::SpecializationMapEntry> = desc
        .spec_constants
        .iter()
        .enumerate()
        .map(|(i, (id, _))| vk::SpecializationMapEntry {
            constant_id: *id,
            offset: 4 * i as u32,
            size: 4,
        })
        .collect();
    let spec = vk::SpecializationInfo::default().map_entries(&entries).data(&data);
    let stages = [
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(desc.vertex.raw)
            .name(c"main")
            .specialization_info(&spec),
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::FRAGMENT)
            .module(desc.fragment.raw)
            .name(c"main")
            .specialization_info(&spec),
    ];
    let bindings = [vk::VertexInputBindingDescription {
        binding: 0,
        stride: desc.layout.stride,
        input_rate: vk::VertexInputRate::VERTEX,
    }];
    let attributes: Vec<_> = desc
        .layout
        .attributes
        .iter()
        .map(|&(location, format, offset)| vk::VertexInputAttributeDescription {
            location,
            binding: 0,
            format,
            offset,
        })
        .collect();
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(&attributes);
    let topology = if desc.lines {
        vk::PrimitiveTopology::LINE_LIST
    } else {
        vk::PrimitiveTopology::TRIANGLE_LIST
    };
    let assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(topology);
    let viewport = vk::PipelineViewportStateCreateInfo::default()
        .viewport_count(1)
        .scissor_count(1);
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(if desc.lines { vk::CullModeFlags::NONE } else { desc.cull })
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(1.0);
    let multisample = vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(desc.samples);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(!desc.lines)
        .depth_compare_op(if desc.lines {
            vk::CompareOp::GREATER_OR_EQUAL
        } else {
            vk::CompareOp::GREATER
        });
    let blend_attachments =
        [vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA)];
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
    let dynamic_states = [
        vk::DynamicState::VIEWPORT,
        vk::DynamicState::SCISSOR,
        vk::DynamicState::LINE_WIDTH,
    ];
    let n_dynamic = if desc.lines { 3 } else { 2 };
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states[..n_dynamic]);
    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(desc.pipeline_layout.raw)
        .render_pass(desc.render_pass.raw)
        .subpass(0);
    // SAFETY: every state struct borrows locals that outlive the call; modules, layout and
    // pass are live.
    let raw = unsafe {
        device
            .raw
            .create_graphics_pipelines(vk::PipelineCache::null(), &[info], None)
    }
    .map_err(|(_, e)| Error::Vulkan {
        call: "vkCreateGraphicsPipelines",
        result: e,
    })?;
    let raw = raw.into_iter().next().ok_or(Error::Vulkan {
        call: "vkCreateGraphicsPipelines",
        result: vk::Result::ERROR_UNKNOWN,
    })?;
    Ok(Pipeline::from_raw(device, raw, desc.name))
}

/// One command pool, one primary command buffer and one fence: record, submit, wait.
pub struct Commands {
    // Field order is drop order: the buffer is freed with its pool.
    /// Two timestamps around each frame, when the queue has valid timestamp bits.
    timestamps: Option<QueryPool>,
    fence: Fence,
    _pool: CommandPool,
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
    /// Where the pixels are copied; `None` when the host reads `color` in place.
    pub readback: Option<&'a Buffer>,
    /// The depth attachment and a buffer to copy it into, when coverage is wanted.
    pub depth: Option<(&'a Image, &'a Buffer)>,
    /// The draws, in order.
    pub draws: Vec<RecordedDraw<'a>>,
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
}

impl Commands {
    /// Creates the pool (resettable buffers), the command buffer and the fence.
    pub fn new(device: &Arc<Device>) -> Result<Commands> {
        let info = vk::CommandPoolCreateInfo::default()
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER)
            .queue_family_index(device.queue_family);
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
            fence,
            _pool: pool,
            cmd,
            device: device.clone(),
        })
    }

    /// Records a whole frame: clear, draws, copy to the readback buffer, host barrier.
    pub fn record_frame(&mut self, f: &FrameRecording) -> Result<()> {
        let d = &self.device.raw;
        let cmd = self.cmd;
        // SAFETY: the command buffer is not pending (every submit is fence-waited before the
        // next recording), and every handle in `f` is live until the submit completes.
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .map_err(Error::vk("vkResetCommandBuffer"))?;
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            d.begin_command_buffer(cmd, &begin)
                .map_err(Error::vk("vkBeginCommandBuffer"))?;
            if let Some(q) = &self.timestamps {
                d.cmd_reset_query_pool(cmd, q.raw, 0, 2);
                d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, q.raw, 0);
            }
            let clears = [
                vk::ClearValue {
                    color: vk::ClearColorValue { float32: f.clear },
                },
                // Reversed-Z: the far plane is 0.
                vk::ClearValue {
                    depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 },
                },
            ];
            let area = vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: f.extent,
            };
            let begin_pass = vk::RenderPassBeginInfo::default()
                .render_pass(f.render_pass.raw)
                .framebuffer(f.framebuffer.raw)
                .render_area(area)
                .clear_values(&clears);
            d.cmd_begin_render_pass(cmd, &begin_pass, vk::SubpassContents::INLINE);
            let viewport = vk::Viewport {
                x: 0.0,
                y: 0.0,
                width: f.extent.width as f32,
                height: f.extent.height as f32,
                min_depth: 0.0,
                max_depth: 1.0,
            };
            d.cmd_set_viewport(cmd, 0, &[viewport]);
            d.cmd_set_scissor(cmd, 0, &[area]);
            let mut bound = vk::Pipeline::null();
            for draw in &f.draws {
                if draw.pipeline.raw != bound {
                    d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, draw.pipeline.raw);
                    bound = draw.pipeline.raw;
                }
                if let Some(w) = draw.line_width {
                    d.cmd_set_line_width(cmd, w);
                }
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    draw.layout.raw,
                    0,
                    &[draw.set],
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
            d.cmd_end_render_pass(cmd);
            let region = vk::BufferImageCopy::default()
                .image_subresource(vk::ImageSubresourceLayers {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    mip_level: 0,
                    base_array_layer: 0,
                    layer_count: 1,
                })
                .image_extent(vk::Extent3D {
                    width: f.extent.width,
                    height: f.extent.height,
                    depth: 1,
                });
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
            let mut barriers = Vec::new();
            if let Some(readback) = f.readback {
                d.cmd_copy_image_to_buffer(
                    cmd,
                    f.color.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    readback.raw,
                    &[region],
                );
                barriers.push(to_host(readback));
            }
            if let Some((depth, buffer)) = f.depth {
                let mut depth_region = region;
                depth_region.image_subresource.aspect_mask = vk::ImageAspectFlags::DEPTH;
                d.cmd_copy_image_to_buffer(
                    cmd,
                    depth.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    buffer.raw,
                    &[depth_region],
                );
                barriers.push(to_host(buffer));
            }
            if !barriers.is_empty() {
                d.cmd_pipeline_barrier(
                    cmd,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::PipelineStageFlags::HOST,
                    vk::DependencyFlags::empty(),
                    &[],
                    &barriers,
                    &[],
                );
            }
            if let Some(q) = &self.timestamps {
                d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, q.raw, 1);
            }
            d.end_command_buffer(cmd).map_err(Error::vk("vkEndCommandBuffer"))
        }
    }

    /// Copies `staging` (tightly packed RGBA8) into all of `image` and leaves the image in
    /// SHADER_READ_ONLY_OPTIMAL for fragment shaders; submits and waits.
    pub fn upload_image(&mut self, staging: &Buffer, image: &Image, extent: vk::Extent2D) -> Result<()> {
        let d = &self.device.raw;
        let cmd = self.cmd;
        let range = super::memory::subresource_range(vk::ImageAspectFlags::COLOR);
        let barrier = |old, new, src_access, dst_access| {
            vk::ImageMemoryBarrier::default()
                .old_layout(old)
                .new_layout(new)
                .src_access_mask(src_access)
                .dst_access_mask(dst_access)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .image(image.raw)
                .subresource_range(range)
        };
        // SAFETY: the command buffer is idle (fence-waited), buffer and image are live, and the
        // copy region lies inside both (the caller sized `staging` for `extent`).
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .map_err(Error::vk("vkResetCommandBuffer"))?;
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            d.begin_command_buffer(cmd, &begin)
                .map_err(Error::vk("vkBeginCommandBuffer"))?;
            // One layout transition with its stages: the copy waits for nothing, the fragment
            // shaders wait for the copy.
            let transition = |old, new, src_access, dst_access, src_stage, dst_stage| {
                d.cmd_pipeline_barrier(
                    cmd,
                    src_stage,
                    dst_stage,
                    vk::DependencyFlags::empty(),
                    &[],
                    &[],
                    &[barrier(old, new, src_access, dst_access)],
                )
            };
            transition(
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::AccessFlags::empty(),
                vk::AccessFlags::TRANSFER_WRITE,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                vk::PipelineStageFlags::TRANSFER,
            );
            let region = vk::BufferImageCopy::default()
                .image_subresource(vk::ImageSubresourceLayers {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    mip_level: 0,
                    base_array_layer: 0,
                    layer_count: 1,
                })
                .image_extent(vk::Extent3D {
                    width: extent.width,
                    height: extent.height,
                    depth: 1,
                });
            d.cmd_copy_buffer_to_image(
                cmd,
                staging.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            );
            transition(
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::AccessFlags::SHADER_READ,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::FRAGMENT_SHADER,
            );
            d.end_command_buffer(cmd).map_err(Error::vk("vkEndCommandBuffer"))?;
        }
        self.submit_and_wait()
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
        self.fence.wait_and_reset()
    }

    /// Submits the recorded buffer without waiting; [`Commands::wait`] before recording again.
    pub fn submit(&self) -> Result<()> {
        let cmds = [self.cmd];
        let submit = vk::SubmitInfo::default().command_buffers(&cmds);
        // SAFETY: the buffer was recorded; the queue is used by this thread only.
        unsafe {
            self.device
                .raw
                .queue_submit(self.device.queue, &[submit], self.fence.raw)
        }
        .map_err(Error::vk("vkQueueSubmit"))
    }
}
