//! The Vulkan layer: every `unsafe` ash call of the crate lives under this module.
//!
//! Each Vulkan object is owned by a wrapper whose `Drop` destroys it; children hold an
//! `Arc<Device>` (which holds an `Arc<Instance>`), so destruction order is always children,
//! device, messenger, instance. See `instance.rs` for how validation messages are counted.

mod device;
mod handles;
mod instance;
mod memory;
mod pipeline;

pub use device::{enumerate, Device, DeviceInfo, DeviceSelector, DEPTH_FORMAT};
pub use handles::{
    CommandPool, DescriptorPool, DescriptorSetLayout, Fence, Framebuffer, Pipeline, PipelineLayout, RenderPass,
    Sampler, ShaderModule,
};
pub use instance::{Instance, InstanceDesc, ValidationLog};
pub use memory::{Buffer, BufferDesc, Image, ImageDesc, MemoryUse};
pub use pipeline::{
    create_graphics_pipeline, create_render_pass, Commands, FrameRecording, GraphicsPipelineDesc, RecordedDraw,
    VertexLayout,
};
pub(crate) use pipeline::{write_texture_descriptor, write_uniform_descriptor};
