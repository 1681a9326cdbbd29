//! Descriptor set layouts, pipeline layouts, the descriptor pool, and writing a set's bindings.

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use super::handles::{DescriptorPool, DescriptorSetLayout, PipelineLayout, Sampler};
use super::memory::{Buffer, Image};
use crate::{Error, Result};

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
        let set = sets.into_iter().next().ok_or(Error::Vulkan {
            call: "vkAllocateDescriptorSets",
            result: vk::Result::ERROR_UNKNOWN,
        })?;
        device.set_name(set, "descriptor set");
        Ok(set)
    }
}

/// Points binding `binding` of `set` at bytes `range` (start, length) of `buffer`: a dynamic
/// uniform buffer (its offset given per draw) where `dynamic`, else a plain one.
pub(crate) fn write_uniform_descriptor(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    buffer: &Buffer,
    range: (u64, u64),
    dynamic: bool,
) {
    let info = [vk::DescriptorBufferInfo {
        buffer: buffer.raw,
        offset: range.0,
        range: range.1,
    }];
    let write = vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(binding)
        .descriptor_type(match dynamic {
            true => vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC,
            false => vk::DescriptorType::UNIFORM_BUFFER,
        })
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
