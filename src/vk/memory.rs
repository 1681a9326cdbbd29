//! Buffers and images, each with its own dedicated memory.
//!
//! Design: the renderer holds a handful of long-lived resources (vertex/index buffers per
//! mesh, one uniform buffer, the attachments and one readback buffer), created when a scene is
//! prepared, never per frame. That is far below `maxMemoryAllocationCount`, so each resource
//! gets one `vkAllocateMemory` of its own; a sub-allocator would add code and buy nothing here.
//!
//! Host-visible memory is always chosen HOST_COHERENT, so no flush or invalidate is needed.

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use crate::{Error, Result};

fn allocate(
    device: &Device,
    req: vk::MemoryRequirements,
    required: vk::MemoryPropertyFlags,
    preferred: vk::MemoryPropertyFlags,
) -> Result<vk::DeviceMemory> {
    let ty = device
        .memory_type(req.memory_type_bits, required, preferred)
        .ok_or_else(|| Error::Unsupported(format!("a memory type with {required:?}")))?;
    let info = vk::MemoryAllocateInfo::default()
        .allocation_size(req.size)
        .memory_type_index(ty);
    // SAFETY: plain allocation on a live device.
    unsafe { device.raw.allocate_memory(&info, None) }.map_err(Error::vk("vkAllocateMemory"))
}

/// Where a buffer's memory should live.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MemoryUse {
    /// Written once from the host, read by the GPU (vertex, index, uniform data). Prefers
    /// DEVICE_LOCAL memory that is also host-visible (all of lavapipe's; a BAR heap elsewhere).
    Upload,
    /// Written by the GPU, read by the host: prefers HOST_CACHED for fast reads.
    Readback,
}

/// What to create a buffer with.
#[derive(Clone, Copy, Debug)]
pub struct BufferDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// Size in bytes (must be non-zero).
    pub size: u64,
    /// How the GPU uses it.
    pub usage: vk::BufferUsageFlags,
    /// Where the memory lives.
    pub memory: MemoryUse,
}

/// A host-visible buffer with its memory, persistently mapped.
pub struct Buffer {
    pub(crate) raw: vk::Buffer,
    memory: vk::DeviceMemory,
    mapped: *mut u8,
    size: u64,
    device: Arc<Device>,
}

// SAFETY: the mapped pointer refers to device memory owned by this struct; access to it goes
// through `&self`/`&mut self` methods, so the usual borrow rules serialise it.
unsafe impl Send for Buffer {}
// SAFETY: as above; `&self` methods only read the mapping.
unsafe impl Sync for Buffer {}

impl Buffer {
    /// Creates the buffer, allocates and binds its memory, and maps it.
    pub fn new(device: &Arc<Device>, desc: &BufferDesc) -> Result<Buffer> {
        if desc.size == 0 {
            return Err(Error::limit(
                format!("size of buffer {}", desc.name),
                0,
                "at least 1 byte",
            ));
        }
        let info = vk::BufferCreateInfo::default()
            .size(desc.size)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        let d = &device.raw;
        // SAFETY: valid create info on a live device.
        let raw = unsafe { d.create_buffer(&info, None) }.map_err(Error::vk("vkCreateBuffer"))?;
        // SAFETY: `raw` is a live buffer of `d`.
        let req = unsafe { d.get_buffer_memory_requirements(raw) };
        let host = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let preferred = match desc.memory {
            MemoryUse::Upload => vk::MemoryPropertyFlags::DEVICE_LOCAL,
            MemoryUse::Readback => vk::MemoryPropertyFlags::HOST_CACHED,
        };
        let memory = match allocate(device, req, host, preferred) {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: `raw` has no memory bound and is used by nothing.
                unsafe { d.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        let mut buffer = Buffer {
            raw,
            memory,
            mapped: std::ptr::null_mut(),
            size: desc.size,
            device: device.clone(),
        };
        // From here on `buffer`'s Drop cleans up on error.
        // SAFETY: fresh memory of a compatible type, offset 0 satisfies any alignment.
        unsafe { d.bind_buffer_memory(raw, memory, 0) }.map_err(Error::vk("vkBindBufferMemory"))?;
        // SAFETY: host-visible memory, mapped once for the buffer's lifetime.
        let mapped = unsafe { d.map_memory(memory, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty()) }
            .map_err(Error::vk("vkMapMemory"))?;
        buffer.mapped = mapped as *mut u8;
        device.set_name(raw, desc.name);
        Ok(buffer)
    }

    /// Size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Copies `bytes` into the buffer at `offset`. The caller makes sure the GPU is not
    /// reading that range (the renderer only writes between fence-waited submits).
    pub fn write(&mut self, offset: u64, bytes: &[u8]) -> Result<()> {
        let end = offset.checked_add(bytes.len() as u64);
        if end.is_none_or(|e| e > self.size) {
            return Err(Error::limit(
                "buffer write end",
                offset + bytes.len() as u64,
                format!("<= {}", self.size),
            ));
        }
        // SAFETY: bounds checked above; the mapping covers the whole buffer and is coherent.
        unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), self.mapped.add(offset as usize), bytes.len()) };
        Ok(())
    }

    /// The buffer's contents, valid after the GPU work that wrote them was fence-waited.
    pub fn bytes(&self) -> &[u8] {
        // SAFETY: the mapping covers `size` bytes for as long as `self` lives.
        unsafe { std::slice::from_raw_parts(self.mapped, self.size as usize) }
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: the renderer waits on its fence before dropping resources, so the GPU no
        // longer uses this buffer; unmapping is implicit in vkFreeMemory.
        unsafe {
            self.device.raw.destroy_buffer(self.raw, None);
            self.device.raw.free_memory(self.memory, None);
        }
    }
}

/// What to create a 2D image with.
#[derive(Clone, Copy, Debug)]
pub struct ImageDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// Width and height in pixels.
    pub extent: vk::Extent2D,
    /// Pixel format.
    pub format: vk::Format,
    /// How it is used.
    pub usage: vk::ImageUsageFlags,
    /// COLOR or DEPTH.
    pub aspect: vk::ImageAspectFlags,
    /// Samples per pixel.
    pub samples: vk::SampleCountFlags,
    /// Linear tiling in host-visible memory, mapped, so the host reads its pixels in place
    /// (a colour target on a device whose memory is the host's: no copy to a buffer).
    pub host_readable: bool,
}

/// A 2D image with its memory and one view of the whole image: device-local and optimally
/// tiled, or (`host_readable`) linear and mapped.
pub struct Image {
    pub(crate) raw: vk::Image,
    pub(crate) view: vk::ImageView,
    memory: vk::DeviceMemory,
    /// For a host-readable image: the mapping and the layout of its one subresource.
    host: Option<HostView>,
    device: Arc<Device>,
}

/// Where a mapped linear image's texels lie.
struct HostView {
    mapped: *const u8,
    layout: vk::SubresourceLayout,
    extent: vk::Extent2D,
}

// SAFETY: the mapped pointer refers to memory owned by the image and is only read, through
// `&self`; the renderer reads it only after waiting for the frame that wrote it.
unsafe impl Send for Image {}
// SAFETY: as above.
unsafe impl Sync for Image {}

impl Image {
    /// Creates image, memory and view. Sizes are checked against `maxImageDimension2D`.
    pub fn new(device: &Arc<Device>, desc: &ImageDesc) -> Result<Image> {
        let max = device.max_image_dimension();
        for (what, v) in [("width", desc.extent.width), ("height", desc.extent.height)] {
            if v == 0 || v > max {
                return Err(Error::limit(
                    format!("{} {what}", desc.name),
                    v,
                    format!("1..={max} (maxImageDimension2D)"),
                ));
            }
        }
        let d = &device.raw;
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(desc.format)
            .extent(vk::Extent3D {
                width: desc.extent.width,
                height: desc.extent.height,
                depth: 1,
            })
            .mip_levels(1)
            .array_layers(1)
            .samples(desc.samples)
            .tiling(if desc.host_readable {
                vk::ImageTiling::LINEAR
            } else {
                vk::ImageTiling::OPTIMAL
            })
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid create info, extent checked against the device limit.
        let raw = unsafe { d.create_image(&info, None) }.map_err(Error::vk("vkCreateImage"))?;
        // SAFETY: `raw` is a live image of `d`.
        let req = unsafe { d.get_image_memory_requirements(raw) };
        let (required, preferred) = if desc.host_readable {
            (
                vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT,
                vk::MemoryPropertyFlags::HOST_CACHED,
            )
        } else {
            (vk::MemoryPropertyFlags::empty(), vk::MemoryPropertyFlags::DEVICE_LOCAL)
        };
        let memory = match allocate(device, req, required, preferred) {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: nothing else refers to `raw`.
                unsafe { d.destroy_image(raw, None) };
                return Err(e);
            }
        };
        let mut image = Image {
            raw,
            view: vk::ImageView::null(),
            memory,
            host: None,
            device: device.clone(),
        };
        // SAFETY: fresh memory of a compatible type.
        unsafe { d.bind_image_memory(raw, memory, 0) }.map_err(Error::vk("vkBindImageMemory"))?;
        if desc.host_readable {
            let subresource = vk::ImageSubresource {
                aspect_mask: desc.aspect,
                mip_level: 0,
                array_layer: 0,
            };
            // SAFETY: a live linear image of `d`; plain query.
            let layout = unsafe { d.get_image_subresource_layout(raw, subresource) };
            // SAFETY: host-visible memory, bound above, mapped once for the image's lifetime.
            let mapped = unsafe { d.map_memory(memory, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty()) }
                .map_err(Error::vk("vkMapMemory"))?;
            image.host = Some(HostView {
                mapped: mapped as *const u8,
                layout,
                extent: desc.extent,
            });
        }
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(desc.format)
            .subresource_range(subresource_range(desc.aspect));
        // SAFETY: the image is live and bound.
        image.view = unsafe { d.create_image_view(&view_info, None) }.map_err(Error::vk("vkCreateImageView"))?;
        device.set_name(raw, desc.name);
        Ok(image)
    }
}

/// The single mip level and layer of an image with `aspect`.
impl Image {
    /// A host-readable image's pixels, tightly packed rows of `bytes_per_pixel` each, top row
    /// first; `None` for an image that is not host-readable. The caller must have waited for
    /// the work that wrote them (which left the image in GENERAL layout, visible to the host).
    pub(crate) fn read_pixels(&self, bytes_per_pixel: usize) -> Option<Vec<u8>> {
        let h = self.host.as_ref()?;
        let row = h.extent.width as usize * bytes_per_pixel;
        let mut out = Vec::with_capacity(row * h.extent.height as usize);
        for y in 0..h.extent.height as usize {
            let start = h.layout.offset as usize + y * h.layout.row_pitch as usize;
            // SAFETY: the subresource layout places row y at `start`, `row` bytes long, inside
            // the mapping, which lives as long as `self`.
            out.extend_from_slice(unsafe { std::slice::from_raw_parts(h.mapped.add(start), row) });
        }
        Some(out)
    }
}

pub(crate) fn subresource_range(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: aspect,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        // SAFETY: the GPU is done with the image (fence-waited); a null view is ignored.
        unsafe {
            self.device.raw.destroy_image_view(self.view, None);
            self.device.raw.destroy_image(self.raw, None);
            self.device.raw.free_memory(self.memory, None);
        }
    }
}
