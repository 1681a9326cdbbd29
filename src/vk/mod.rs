//! The Vulkan layer: every `unsafe` ash call of the crate lives under this module.
//!
//! Each Vulkan object is owned by a wrapper whose `Drop` destroys it; children hold an
//! `Arc<Device>` (which holds an `Arc<Instance>`), so destruction order is always children,
//! device, messenger, instance. See `instance.rs` for how validation messages are counted.

mod commands;
mod descriptor;
mod device;
#[cfg(feature = "fault-injection")]
pub mod faults;
mod handles;
mod in_flight;
mod instance;
mod memory;
mod pipeline;
mod render_pass;
mod shadow;

pub use device::{enumerate, Device, DeviceInfo, DeviceSelector, DEPTH_FORMAT};
pub use instance::{process_validation_messages, Instance, InstanceDesc, ValidationLog, ALLOWED_MESSAGES};

// The renderer's building blocks: crate-internal, so the public surface is the device and
// instance alone.
pub(crate) use commands::{Commands, FrameRecording, RecordedDraw, ShadowDraw, ShadowRecording};
pub(crate) use descriptor::{write_texture_descriptor, write_uniform_descriptor};
pub(crate) use handles::{
    DescriptorPool, DescriptorSetLayout, Framebuffer, Pipeline, PipelineLayout, RenderPass, Sampler, SamplerDesc,
    ShaderModule,
};
pub(crate) use memory::{Buffer, BufferDesc, Image, ImageDesc, MemoryUse};
pub(crate) use pipeline::{create_graphics_pipeline, GraphicsPipelineDesc, VertexLayout};
pub(crate) use render_pass::create_render_pass;
pub(crate) use shadow::{create_shadow_pass, create_shadow_pipeline};
