//! Buffers and images, their memory sub-allocated by `gpu-allocator` from a few large
//! `VkDeviceMemory` blocks (see [`Device::memory_blocks`]).
//!
//! Host-visible memory is always chosen HOST_COHERENT, so no flush or invalidate is needed;
//! the allocator keeps host-visible blocks mapped, and a buffer's mapping is its slice of one.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::device::Device;
use super::in_flight::LastUse;
use crate::{Error, Result};

/// Memory for `req` at `location` from the device's allocator (`linear`: a buffer or a
/// linear image, which the allocator keeps apart from tiled images on a granularity
/// boundary).
fn allocate(
    device: &Device,
    name: &str,
    req: vk::MemoryRequirements,
    location: MemoryLocation,
    linear: bool,
) -> Result<Allocation> {
    let mut guard = device
        .allocator
        .lock()
        .map_err(|_| Error::Internal("the memory allocator's lock is poisoned".into()))?;
    let allocator = guard
        .as_mut()
        .ok_or_else(|| Error::Internal("the memory allocator is gone".into()))?;
    allocator
        .allocate(&AllocationCreateDesc {
            name,
            requirements: req,
            location,
            linear,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })
        .map_err(|e| match e {
            gpu_allocator::AllocationError::OutOfMemory => Error::Vulkan {
                call: "vkAllocateMemory",
                result: vk::Result::ERROR_OUT_OF_DEVICE_MEMORY,
            },
            gpu_allocator::AllocationError::FailedToMap(_) => Error::Vulkan {
                call: "vkMapMemory",
                result: vk::Result::ERROR_MEMORY_MAP_FAILED,
            },
            gpu_allocator::AllocationError::NoCompatibleMemoryTypeFound => {
                Error::Unsupported(format!("a memory type for {name} ({location:?})"))
            }
            e => Error::Internal(format!("allocating {name}: {e}")),
        })
}

/// Returns `allocation` to the device's allocator (after its buffer or image is destroyed).
fn free(device: &Device, allocation: Allocation) {
    if let Ok(mut guard) = device.allocator.lock() {
        if let Some(allocator) = guard.as_mut() {
            let _ = allocator.free(allocation);
        }
    }
}

/// Where a buffer's memory should live.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MemoryUse {
    /// Written from the host, read by the GPU (uniforms, staging, and static meshes where the
    /// device's memory is host-visible anyway). Prefers DEVICE_LOCAL memory that is also
    /// host-visible (all of lavapipe's; a BAR heap elsewhere).
    Upload,
    /// Read by the GPU alone, filled by a copy from a staging buffer (static meshes on a
    /// discrete GPU): DEVICE_LOCAL, not mapped.
    Device,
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

/// A buffer with its memory: host-visible and persistently mapped, or (`MemoryUse::Device`)
/// device-local and unmapped. Host access waits for the submission that last used it.
pub struct Buffer {
    pub(crate) raw: vk::Buffer,
    /// Taken back to the allocator on drop.
    allocation: Option<Allocation>,
    /// Null for a device-local buffer.
    mapped: *mut u8,
    size: u64,
    /// The submission that last used it: host access and destruction wait for it.
    pub(crate) last_use: LastUse,
    device: Arc<Device>,
}

// SAFETY: the mapped pointer refers to device memory this struct's allocation owns. Host
// access goes through `&self`/`&mut self` methods, so the borrow rules serialise it against
// itself, and each waits first for the GPU work that uses the buffer (`last_use`).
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
        let location = match desc.memory {
            MemoryUse::Upload => MemoryLocation::CpuToGpu,
            MemoryUse::Device => MemoryLocation::GpuOnly,
            MemoryUse::Readback => MemoryLocation::GpuToCpu,
        };
        let allocation = match allocate(device, desc.name, req, location, true) {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: `raw` has no memory bound and is used by nothing.
                unsafe { d.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        let (memory, offset) = (memory_of(&allocation), allocation.offset());
        let mapped = allocation.mapped_ptr().map(|p| p.as_ptr() as *mut u8);
        let buffer = Buffer {
            raw,
            allocation: Some(allocation),
            mapped: mapped.unwrap_or(std::ptr::null_mut()),
            size: desc.size,
            last_use: LastUse::default(),
            device: device.clone(),
        };
        // From here on `buffer`'s Drop cleans up on error.
        if mapped.is_none() && desc.memory != MemoryUse::Device {
            return Err(Error::Internal(format!(
                "buffer {}: host-visible memory is not mapped",
                desc.name
            )));
        }
        // SAFETY: the allocation is of a compatible type, `offset` meets `req.alignment`, and
        // nothing else is bound to this range.
        unsafe { d.bind_buffer_memory(raw, memory, offset) }.map_err(Error::vk("vkBindBufferMemory"))?;
        device.set_name(raw, desc.name);
        Ok(buffer)
    }

    /// Size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Copies `bytes` into the buffer at `offset`, once the GPU work that uses the buffer has
    /// finished.
    pub fn write(&mut self, offset: u64, bytes: &[u8]) -> Result<()> {
        self.last_use.wait()?;
        if self.mapped.is_null() {
            return Err(Error::Internal("a write to a device-local buffer".into()));
        }
        let end = offset.checked_add(bytes.len() as u64);
        if end.is_none_or(|e| e > self.size) {
            return Err(Error::limit(
                "buffer write end",
                offset + bytes.len() as u64,
                format!("<= {}", self.size),
            ));
        }
        // SAFETY: bounds checked above; the mapping covers the whole buffer and is coherent;
        // no GPU work uses the buffer now, and `&mut self` excludes other host access.
        unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), self.mapped.add(offset as usize), bytes.len()) };
        Ok(())
    }

    /// Waits until no submitted GPU work uses the buffer.
    pub fn wait_idle(&self) -> Result<()> {
        self.last_use.wait()
    }

    /// The buffer's contents, once the GPU work that uses (writes) it has finished.
    pub fn bytes(&self) -> Result<&[u8]> {
        self.last_use.wait()?;
        if self.mapped.is_null() {
            return Err(Error::Internal("a read of a device-local buffer".into()));
        }
        // SAFETY: the mapping covers `size` bytes for as long as `self` lives, and no GPU work
        // writes it now (waited above; new work needs `&mut` to the renderer that records it,
        // while this borrow lives).
        Ok(unsafe { std::slice::from_raw_parts(self.mapped, self.size as usize) })
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // Best effort: a wait that fails left the device idle (see `Fence::wait_and_reset`).
        let _ = self.last_use.wait();
        // SAFETY: the submission that used the buffer last has finished (waited above).
        unsafe { self.device.raw.destroy_buffer(self.raw, None) };
        if let Some(a) = self.allocation.take() {
            free(&self.device, a);
        }
    }
}

/// The block an allocation lies in.
fn memory_of(allocation: &Allocation) -> vk::DeviceMemory {
    // SAFETY: the handle is only bound to a resource, never freed here: the allocator owns it.
    unsafe { allocation.memory() }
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
    /// Mip levels (1: none); the view covers them all.
    pub mip_levels: u32,
}

/// A 2D image with its memory and one view of the whole image: device-local and optimally
/// tiled, or (`host_readable`) linear and mapped.
pub struct Image {
    pub(crate) raw: vk::Image,
    pub(crate) view: vk::ImageView,
    /// Taken back to the allocator on drop.
    allocation: Option<Allocation>,
    /// For a host-readable image: the mapping and the layout of its one subresource.
    host: Option<HostView>,
    /// The submission that last used it: host reads and destruction wait for it.
    pub(crate) last_use: LastUse,
    device: Arc<Device>,
}

/// Where a mapped linear image's texels lie.
struct HostView {
    mapped: *const u8,
    layout: vk::SubresourceLayout,
    extent: vk::Extent2D,
}

// SAFETY: the mapped pointer refers to memory the image's allocation owns and is only read, through
// `&self`, after waiting for the GPU work that uses the image (`last_use`).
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
            .mip_levels(desc.mip_levels.max(1))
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
        let location = if desc.host_readable {
            MemoryLocation::GpuToCpu
        } else {
            MemoryLocation::GpuOnly
        };
        let allocation = match allocate(device, desc.name, req, location, desc.host_readable) {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: nothing else refers to `raw`.
                unsafe { d.destroy_image(raw, None) };
                return Err(e);
            }
        };
        let (memory, offset) = (memory_of(&allocation), allocation.offset());
        let mapped = allocation.mapped_ptr().map(|p| p.as_ptr() as *const u8);
        let mut image = Image {
            raw,
            view: vk::ImageView::null(),
            allocation: Some(allocation),
            host: None,
            last_use: LastUse::default(),
            device: device.clone(),
        };
        // SAFETY: the allocation is of a compatible type, `offset` meets `req.alignment`, and
        // nothing else is bound to this range.
        unsafe { d.bind_image_memory(raw, memory, offset) }.map_err(Error::vk("vkBindImageMemory"))?;
        if desc.host_readable {
            let mapped = mapped
                .ok_or_else(|| Error::Internal(format!("image {}: host-visible memory is not mapped", desc.name)))?;
            let subresource = vk::ImageSubresource {
                aspect_mask: desc.aspect,
                mip_level: 0,
                array_layer: 0,
            };
            // SAFETY: a live linear image of `d`; plain query.
            let layout = unsafe { d.get_image_subresource_layout(raw, subresource) };
            image.host = Some(HostView {
                mapped,
                layout,
                extent: desc.extent,
            });
        }
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(desc.format)
            .subresource_range(vk::ImageSubresourceRange {
                level_count: desc.mip_levels.max(1),
                ..subresource_range(desc.aspect)
            });
        // SAFETY: the image is live and bound.
        image.view = unsafe { d.create_image_view(&view_info, None) }.map_err(Error::vk("vkCreateImageView"))?;
        device.set_name(raw, desc.name);
        Ok(image)
    }
}

/// The single mip level and layer of an image with `aspect`.
impl Image {
    /// A host-readable image's pixels, tightly packed rows of `bytes_per_pixel` each, top row
    /// first, once the GPU work that writes them has finished (the render pass leaves the
    /// image in GENERAL layout, visible to the host); `None` for an image that is not
    /// host-readable.
    pub(crate) fn read_pixels(&self, bytes_per_pixel: usize) -> Result<Option<Vec<u8>>> {
        self.last_use.wait()?;
        let Some(h) = self.host.as_ref() else {
            return Ok(None);
        };
        let row = h.extent.width as usize * bytes_per_pixel;
        let mut out = Vec::with_capacity(row * h.extent.height as usize);
        for y in 0..h.extent.height as usize {
            let start = h.layout.offset as usize + y * h.layout.row_pitch as usize;
            // SAFETY: the subresource layout places row y at `start`, `row` bytes long, inside
            // the mapping, which lives as long as `self`.
            out.extend_from_slice(unsafe { std::slice::from_raw_parts(h.mapped.add(start), row) });
        }
        Ok(Some(out))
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
        // Best effort, as for a buffer.
        let _ = self.last_use.wait();
        // SAFETY: the GPU is done with the image (waited above); a null view is ignored.
        unsafe {
            self.device.raw.destroy_image_view(self.view, None);
            self.device.raw.destroy_image(self.raw, None);
        }
        if let Some(a) = self.allocation.take() {
            free(&self.device, a);
        }
    }
}
