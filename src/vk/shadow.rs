//! The shadow pass's objects: a depth-only render pass over the atlas, its framebuffer, the
//! depth-only pipeline with slope-scaled bias, and the comparison sampler the mesh shaders
//! read the atlas through.

use std::sync::Arc;

use ash::vk;

use super::device::{Device, DEPTH_FORMAT};
use super::handles::{Framebuffer, Pipeline, PipelineLayout, RenderPass, Sampler, ShaderModule};
use super::memory::Image;
use crate::{Error, Result};

/// The depth-only pass: the atlas cleared to 1 (standard Z), stored, and left in
/// SHADER_READ_ONLY_OPTIMAL for the frame's fragments to sample.
pub fn create_shadow_pass(device: &Arc<Device>) -> Result<RenderPass> {
    let attachments = [vk::AttachmentDescription::default()
        .format(DEPTH_FORMAT)
        .samples(vk::SampleCountFlags::TYPE_1)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::STORE)
        .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
        .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
        .initial_layout(vk::ImageLayout::UNDEFINED)
        .final_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)];
    let depth_ref = vk::AttachmentReference {
        attachment: 0,
        layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
    };
    let subpasses = [vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .depth_stencil_attachment(&depth_ref)];
    let tests = vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
    let depth_rw = vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE;
    let dependencies = [
        // The last frame's reads of this atlas happen before it is cleared and drawn again.
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(vk::PipelineStageFlags::FRAGMENT_SHADER)
            .src_access_mask(vk::AccessFlags::empty())
            .dst_stage_mask(tests)
            .dst_access_mask(depth_rw),
        // Its depth is written before the frame's fragments compare against it.
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(tests)
            .src_access_mask(vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags::FRAGMENT_SHADER)
            .dst_access_mask(vk::AccessFlags::SHADER_READ),
    ];
    let info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpasses)
        .dependencies(&dependencies);
    // SAFETY: `info` borrows locals that outlive the call.
    let raw = unsafe { device.raw.create_render_pass(&info, None) }.map_err(Error::vk("vkCreateRenderPass"))?;
    Ok(RenderPass::from_raw(device, raw, "shadow pass"))
}

impl Framebuffer {
    /// The shadow pass's framebuffer over the whole `atlas`.
    pub fn shadow_atlas(
        device: &Arc<Device>,
        pass: &RenderPass,
        atlas: &Image,
        extent: vk::Extent2D,
    ) -> Result<Framebuffer> {
        Framebuffer::of_views(device, pass, &[atlas.view], extent, "shadow framebuffer")
    }
}

impl PipelineLayout {
    /// The shadow pipeline's layout: no sets, one mat4 of push constants for the vertex stage.
    pub fn shadow(device: &Arc<Device>) -> Result<PipelineLayout> {
        let ranges = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::VERTEX,
            offset: 0,
            size: 64,
        }];
        let info = vk::PipelineLayoutCreateInfo::default().push_constant_ranges(&ranges);
        // SAFETY: plain creation.
        let raw =
            unsafe { device.raw.create_pipeline_layout(&info, None) }.map_err(Error::vk("vkCreatePipelineLayout"))?;
        Ok(PipelineLayout::from_raw(device, raw, "shadow pipeline layout"))
    }
}

impl Sampler {
    /// The atlas's sampler: a depth comparison (lit where the point's depth ≤ the stored one)
    /// filtered 2×2 by LINEAR, clamped at the edges (the shaders keep taps within a tile).
    pub fn depth_compare(device: &Arc<Device>) -> Result<Sampler> {
        let edge = vk::SamplerAddressMode::CLAMP_TO_EDGE;
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(edge)
            .address_mode_v(edge)
            .address_mode_w(edge)
            .compare_enable(true)
            .compare_op(vk::CompareOp::LESS_OR_EQUAL)
            .max_lod(0.0);
        // SAFETY: plain creation.
        let raw = unsafe { device.raw.create_sampler(&info, None) }.map_err(Error::vk("vkCreateSampler"))?;
        Ok(Sampler::from_raw(device, raw, "shadow sampler"))
    }
}

/// The shadow pass's pipeline for vertices `stride` bytes apart (the position first, three
/// floats): depth only, both faces, LESS_OR_EQUAL, with the depth bias `(constant, slope)`.
pub fn create_shadow_pipeline(
    device: &Arc<Device>,
    vertex: &ShaderModule,
    stride: u32,
    bias: (f32, f32),
    layout: &PipelineLayout,
    pass: &RenderPass,
) -> Result<Pipeline> {
    let stages = [vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::VERTEX)
        .module(vertex.raw)
        .name(c"main")];
    let bindings = [vk::VertexInputBindingDescription {
        binding: 0,
        stride,
        input_rate: vk::VertexInputRate::VERTEX,
    }];
    let attributes = [vk::VertexInputAttributeDescription {
        location: 0,
        binding: 0,
        format: vk::Format::R32G32B32_SFLOAT,
        offset: 0,
    }];
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(&attributes);
    let assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default()
        .viewport_count(1)
        .scissor_count(1);
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(vk::CullModeFlags::NONE)
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .depth_bias_enable(true)
        .depth_bias_constant_factor(bias.0)
        .depth_bias_slope_factor(bias.1)
        .line_width(1.0);
    let multisample =
        vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(true)
        .depth_compare_op(vk::CompareOp::LESS_OR_EQUAL);
    let blend = vk::PipelineColorBlendStateCreateInfo::default();
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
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
        .layout(layout.raw)
        .render_pass(pass.raw)
        .subpass(0);
    super::pipeline::create(device, &info, &format!("shadow pipeline, stride {stride}"))
}
