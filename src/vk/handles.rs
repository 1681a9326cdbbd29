//! Owning wrappers for the Vulkan objects that are a bare handle plus a destroy call.
//!
//! Each wrapper keeps an `Arc<Device>`, so the device outlives it, and destroys its handle in
//! `Drop`. The renderer waits on its fence before dropping anything, so no handle is destroyed
//! while the GPU still uses it.

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use crate::{Error, Result};

macro_rules! owned_handle {
    ($(#[$doc:meta])* $name:ident, $ty:ty, $destroy:ident) => {
        $(#[$doc])*
        pub struct $name {
            pub(crate) raw: $ty,
            device: Arc<Device>,
        }

        impl $name {
            /// Takes ownership of `raw`, which must have been created from `device`.
            pub(crate) fn from_raw(device: &Arc<Device>, raw: $ty, name: &str) -> $name {
                device.set_name(raw, name);
                $name { raw, device: device.clone() }
            }
        }

        impl Drop for $name {
            fn drop(&mut self) {
                // SAFETY: created from `self.device`, and no longer in use (see module docs).
                unsafe { self.device.raw.$destroy(self.raw, None) };
            }
        }
    };
}

owned_handle!(
    /// An owned `VkShaderModule`.
    ShaderModule, vk::ShaderModule, destroy_shader_module
);
owned_handle!(
    /// An owned `VkRenderPass`.
    RenderPass, vk::RenderPass, destroy_render_pass
);
owned_handle!(
    /// An owned `VkFramebuffer`.
    Framebuffer, vk::Framebuffer, destroy_framebuffer
);
owned_handle!(
    /// An owned `VkPipelineLayout`.
    PipelineLayout, vk::PipelineLayout, destroy_pipeline_layout
);
owned_handle!(
    /// An owned `VkPipeline`.
    Pipeline, vk::Pipeline, destroy_pipeline
);
owned_handle!(
    /// An owned `VkDescriptorSetLayout`.
    DescriptorSetLayout, vk::DescriptorSetLayout, destroy_descriptor_set_layout
);
owned_handle!(
    /// An owned `VkDescriptorPool`; its sets are freed with it.
    DescriptorPool, vk::DescriptorPool, destroy_descriptor_pool
);
owned_handle!(
    /// An owned `VkCommandPool`; its command buffers are freed with it.
    CommandPool, vk::CommandPool, destroy_command_pool
);
owned_handle!(
    /// An owned `VkSampler`.
    Sampler, vk::Sampler, destroy_sampler
);
owned_handle!(
    /// An owned `VkQueryPool`.
    QueryPool, vk::QueryPool, destroy_query_pool
);
owned_handle!(
    /// An owned `VkFence`.
    Fence, vk::Fence, destroy_fence
);

impl ShaderModule {
    /// Creates a module from SPIR-V bytes (any alignment; decoded with `ash::util::read_spv`).
    pub fn new(device: &Arc<Device>, name: &'static str, spv: &[u8]) -> Result<ShaderModule> {
        let words = ash::util::read_spv(&mut std::io::Cursor::new(spv)).map_err(|e| Error::Shader {
            name,
            message: e.to_string(),
        })?;
        let info = vk::ShaderModuleCreateInfo::default().code(&words);
        // SAFETY: `words` is SPIR-V produced by our build script and outlives the call.
        let raw = unsafe { device.raw.create_shader_module(&info, None) }.map_err(Error::vk("vkCreateShaderModule"))?;
        Ok(ShaderModule::from_raw(device, raw, name))
    }
}

impl Fence {
    /// Creates an unsignalled fence.
    pub fn new(device: &Arc<Device>, name: &str) -> Result<Fence> {
        // SAFETY: plain creation.
        let raw = unsafe { device.raw.create_fence(&vk::FenceCreateInfo::default(), None) }
            .map_err(Error::vk("vkCreateFence"))?;
        Ok(Fence::from_raw(device, raw, name))
    }

    /// Waits for the fence (no timeout: lavapipe frames can take seconds) and resets it.
    pub fn wait_and_reset(&self) -> Result<()> {
        let d = &self.device.raw;
        // SAFETY: the fence is live; waiting and resetting are externally synchronised by
        // `&self` being the only user.
        unsafe {
            if let Err(e) = d.wait_for_fences(&[self.raw], true, u64::MAX) {
                // The submission may still be running (or, on a lost device, never report):
                // wait for the whole device before anything it uses can be destroyed on the
                // error path, and leave the fence unsignaled for the next submission. Both
                // are best effort; the wait's error is the one reported.
                let _ = d.device_wait_idle();
                let _ = d.reset_fences(&[self.raw]);
                return Err(Error::vk("vkWaitForFences")(e));
            }
            d.reset_fences(&[self.raw]).map_err(Error::vk("vkResetFences"))
        }
    }
}

/// What a sampler filters and addresses by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SamplerDesc {
    /// Magnification filter.
    pub mag: vk::Filter,
    /// Minification filter.
    pub min: vk::Filter,
    /// How levels are chosen, where there are mipmaps; `None`: level 0 only.
    pub mipmap: Option<vk::SamplerMipmapMode>,
    /// Addressing along u and v.
    pub wrap: [vk::SamplerAddressMode; 2],
}

impl Sampler {
    /// A sampler as `desc` says; bilinear, repeat and no mipmaps is what the lecture's
    /// `texture(Texture0, TexCoord)` does on an unmipmapped GL texture with GL_LINEAR.
    pub fn new(device: &Arc<Device>, desc: &SamplerDesc) -> Result<Sampler> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(desc.mag)
            .min_filter(desc.min)
            .mipmap_mode(desc.mipmap.unwrap_or(vk::SamplerMipmapMode::NEAREST))
            .address_mode_u(desc.wrap[0])
            .address_mode_v(desc.wrap[1])
            .address_mode_w(desc.wrap[0])
            .max_lod(if desc.mipmap.is_some() { vk::LOD_CLAMP_NONE } else { 0.0 });
        // SAFETY: plain creation.
        let raw = unsafe { device.raw.create_sampler(&info, None) }.map_err(Error::vk("vkCreateSampler"))?;
        Ok(Sampler::from_raw(device, raw, "texture sampler"))
    }
}
