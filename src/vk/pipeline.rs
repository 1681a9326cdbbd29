//! Graphics pipelines: vertex input, specialization constants, reversed-Z depth, culling.

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use super::handles::{Pipeline, PipelineLayout, RenderPass, ShaderModule};
use crate::{Error, Result};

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
    /// Run the fragment shader once per sample (minSampleShading 1), not once per pixel;
    /// needs the device's `sampleRateShading`.
    pub sample_shading: bool,
    /// Colour attachments after the first in the pass (its output passes).
    pub extra_attachments: usize,
    /// Whether the fragment stage writes them (fragment outputs 1, 2, …); a pipeline that
    /// does not leaves them as they were (its write mask there is empty).
    pub writes_extras: bool,
    /// Blends a premultiplied colour over the attachment's (ONE, ONE_MINUS_SRC_ALPHA), tested
    /// against depth without writing it.
    pub blend: bool,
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
    let multisample = vk::PipelineMultisampleStateCreateInfo::default()
        .rasterization_samples(desc.samples)
        .sample_shading_enable(desc.sample_shading)
        .min_sample_shading(if desc.sample_shading { 1.0 } else { 0.0 });
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(!desc.lines && !desc.blend)
        .depth_compare_op(if desc.lines {
            vk::CompareOp::GREATER_OR_EQUAL
        } else {
            vk::CompareOp::GREATER
        });
    let extra_mask = if desc.writes_extras {
        vk::ColorComponentFlags::RGBA
    } else {
        vk::ColorComponentFlags::empty()
    };
    let colour = vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA);
    let colour = match desc.blend {
        true => colour
            .blend_enable(true)
            .src_color_blend_factor(vk::BlendFactor::ONE)
            .dst_color_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .color_blend_op(vk::BlendOp::ADD)
            .src_alpha_blend_factor(vk::BlendFactor::ONE)
            .dst_alpha_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .alpha_blend_op(vk::BlendOp::ADD),
        false => colour,
    };
    let mut blend_attachments = vec![colour];
    blend_attachments.resize(
        1 + desc.extra_attachments,
        vk::PipelineColorBlendAttachmentState::default().color_write_mask(extra_mask),
    );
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
    create(device, &info, desc.name)
}

/// One pipeline from `info`, whose state structs, modules, layout and pass are live.
pub(super) fn create(device: &Arc<Device>, info: &vk::GraphicsPipelineCreateInfo, name: &str) -> Result<Pipeline> {
    // SAFETY: every state struct `info` points at outlives the call (the caller's locals);
    // its modules, layout and pass are live.
    let raw = unsafe {
        device
            .raw
            .create_graphics_pipelines(vk::PipelineCache::null(), std::slice::from_ref(info), None)
    }
    .map_err(|(_, e)| Error::Vulkan {
        call: "vkCreateGraphicsPipelines",
        result: e,
    })?;
    let raw = raw.into_iter().next().ok_or(Error::Vulkan {
        call: "vkCreateGraphicsPipelines",
        result: vk::Result::ERROR_UNKNOWN,
    })?;
    Ok(Pipeline::from_raw(device, raw, name))
}
