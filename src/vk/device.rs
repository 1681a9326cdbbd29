//! Physical-device choice and the logical device.
//!
//! Design: [`Device`] owns the `VkDevice`, its graphics queue, and the facts later code needs
//! (memory types, limits, name). Every other wrapper in `vk/` holds an `Arc<Device>`, so the
//! device is destroyed last, after a `vkDeviceWaitIdle`; the device in turn holds its
//! `Arc<Instance>`.
//!
//! Choice: among devices with a graphics queue, Vulkan 1.1, an `R8G8B8A8_UNORM` colour
//! attachment and a `D32_SFLOAT` depth attachment, prefer discrete > integrated > virtual >
//! CPU > other, unless a selector (index or name substring) picks one.

use std::fmt::Write as _;
use std::sync::Arc;

use ash::vk;

use super::instance::Instance;
use crate::{Error, Result};

/// The depth format the renderer uses (reversed-Z needs the float range).
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// Which device to use.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum DeviceSelector {
    /// The best suitable device by type.
    #[default]
    Best,
    /// The device at this index in `vkEnumeratePhysicalDevices` order.
    Index(usize),
    /// The first suitable device whose name contains this (case-insensitive).
    Name(String),
}

impl DeviceSelector {
    /// `"3"` selects by index, anything else by name substring.
    pub fn parse(s: &str) -> DeviceSelector {
        match s.parse::<usize>() {
            Ok(i) => DeviceSelector::Index(i),
            Err(_) => DeviceSelector::Name(s.to_string()),
        }
    }
}

/// One physical device as the loader reports it.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    /// Index in enumeration order (what `--device N` takes).
    pub index: usize,
    /// `deviceName`.
    pub name: String,
    /// `deviceType`.
    pub kind: vk::PhysicalDeviceType,
    /// `apiVersion`, as major.minor.patch.
    pub api: String,
    /// `None` when usable, else why not.
    pub unusable: Option<String>,
}

fn type_rank(kind: vk::PhysicalDeviceType) -> u32 {
    match kind {
        vk::PhysicalDeviceType::DISCRETE_GPU => 0,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 3,
        _ => 4,
    }
}

fn type_name(kind: vk::PhysicalDeviceType) -> &'static str {
    match kind {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
        vk::PhysicalDeviceType::CPU => "CPU",
        _ => "other",
    }
}

impl std::fmt::Display for DeviceInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "#{} {} ({}, Vulkan {})",
            self.index,
            self.name,
            type_name(self.kind),
            self.api
        )?;
        if let Some(why) = &self.unusable {
            write!(f, " — unusable: {why}")?;
        }
        Ok(())
    }
}

/// Why `pd` cannot serve the renderer, or `None` (then also its graphics queue family).
fn check(instance: &ash::Instance, pd: vk::PhysicalDevice) -> std::result::Result<u32, String> {
    // SAFETY: `pd` came from this instance; these are plain queries.
    let (props, families) = unsafe {
        (
            instance.get_physical_device_properties(pd),
            instance.get_physical_device_queue_family_properties(pd),
        )
    };
    if props.api_version < vk::API_VERSION_1_1 {
        return Err("needs Vulkan 1.1".into());
    }
    let family = families
        .iter()
        .position(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS))
        .ok_or("no graphics queue")? as u32;
    let supports = |format, feature| {
        // SAFETY: plain query.
        let p = unsafe { instance.get_physical_device_format_properties(pd, format) };
        p.optimal_tiling_features.contains(feature)
    };
    if !supports(DEPTH_FORMAT, vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT) {
        return Err("no D32_SFLOAT depth attachment".into());
    }
    let colour = vk::FormatFeatureFlags::COLOR_ATTACHMENT | vk::FormatFeatureFlags::TRANSFER_SRC;
    if !supports(vk::Format::R8G8B8A8_UNORM, colour) {
        return Err("no R8G8B8A8_UNORM colour attachment".into());
    }
    Ok(family)
}

fn version(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

/// Lists the physical devices with whether each is usable.
pub fn enumerate(instance: &Instance) -> Result<Vec<DeviceInfo>> {
    // SAFETY: plain query.
    let pds = unsafe { instance.raw.enumerate_physical_devices() }.map_err(Error::vk("vkEnumeratePhysicalDevices"))?;
    Ok(pds
        .iter()
        .enumerate()
        .map(|(index, &pd)| {
            // SAFETY: plain query.
            let p = unsafe { instance.raw.get_physical_device_properties(pd) };
            DeviceInfo {
                index,
                name: p
                    .device_name_as_c_str()
                    .map(|c| c.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                kind: p.device_type,
                api: version(p.api_version),
                unusable: check(&instance.raw, pd).err(),
            }
        })
        .collect())
}

/// An owned logical device with one graphics queue.
pub struct Device {
    pub(crate) raw: ash::Device,
    pub(crate) queue: vk::Queue,
    pub(crate) queue_family: u32,
    pub(crate) limits: vk::PhysicalDeviceLimits,
    pub(crate) wide_lines: bool,
    /// Whether `sampleRateShading` is on: fragments may run once per sample.
    pub(crate) sample_rate_shading: bool,
    /// Whether `independentBlend` is on: silhouettes can leave the output passes unwritten.
    pub(crate) independent_blend: bool,
    /// Whether the float colour format (R32G32B32A32_SFLOAT) can be blended into, which
    /// Vulkan does not require (the 8-bit formats it does).
    pub(crate) float_blend: bool,
    /// The sample counts of a multisampled R32_UINT colour attachment (the id pass; Vulkan
    /// guarantees none beyond 1).
    pub(crate) integer_color_samples: vk::SampleCountFlags,
    /// Valid bits of the graphics queue's timestamps (0: no timestamps).
    pub(crate) timestamp_bits: u32,
    /// Colour formats the renderer may render into linear, host-visible images that the host
    /// reads in place: on a CPU device only, whose memory is the host's anyway, so the copy
    /// to a readback buffer is pure overhead (on a GPU, linear targets are slow or absent).
    host_targets: Vec<vk::Format>,
    /// Whether the host can map all of the device-local memory (a CPU device, an integrated
    /// GPU, resizable BAR): then static meshes are written in place, with no staging copy.
    pub(crate) mappable_device_memory: bool,
    debug_utils: Option<ash::ext::debug_utils::Device>,
    info: DeviceInfo,
    /// What has been created on this device, by kind (see [`Device::created`]).
    created: std::sync::Mutex<Vec<(vk::ObjectType, u64)>>,
    /// Shadow passes recorded (atlases drawn), for [`Device::shadow_passes`].
    pub(super) shadow_passes: std::sync::atomic::AtomicU64,
    /// Sub-allocates every buffer's and image's memory from a few large blocks
    /// (`gpu-allocator`), instead of one `vkAllocateMemory` each: `maxMemoryAllocationCount`
    /// is 4096 on many GPUs. `None` only while the device is being destroyed.
    pub(crate) allocator: std::sync::Mutex<Option<gpu_allocator::vulkan::Allocator>>,
    // Keeps the instance alive until this device is destroyed.
    _instance: Arc<Instance>,
}

impl Device {
    /// Picks a physical device by `selector` and creates the logical device.
    pub fn new(instance: &Arc<Instance>, selector: &DeviceSelector) -> Result<Arc<Device>> {
        let infos = enumerate(instance)?;
        // SAFETY: plain query (same order as `enumerate`).
        let pds =
            unsafe { instance.raw.enumerate_physical_devices() }.map_err(Error::vk("vkEnumeratePhysicalDevices"))?;
        let usable = |i: &&DeviceInfo| i.unusable.is_none();
        let chosen = match selector {
            DeviceSelector::Best => infos.iter().filter(usable).min_by_key(|i| (type_rank(i.kind), i.index)),
            DeviceSelector::Index(n) => infos.iter().filter(usable).find(|i| i.index == *n),
            DeviceSelector::Name(s) => {
                let s = s.to_lowercase();
                infos.iter().filter(usable).find(|i| i.name.to_lowercase().contains(&s))
            }
        };
        let Some(info) = chosen.cloned() else {
            let mut found = String::new();
            for i in &infos {
                let _ = write!(found, "{}{i}", if found.is_empty() { "" } else { "; " });
            }
            if found.is_empty() {
                found = "no Vulkan devices at all (is mesa-vulkan-drivers installed?)".into();
            }
            return Err(Error::NoDevice {
                selector: match selector {
                    DeviceSelector::Best => String::new(),
                    DeviceSelector::Index(n) => format!(" for --device {n}"),
                    DeviceSelector::Name(s) => format!(" for --device {s:?}"),
                },
                found,
            });
        };
        let physical = pds[info.index];
        let queue_family = check(&instance.raw, physical).map_err(Error::Unsupported)?;

        let priorities = [1.0f32];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        // SAFETY: plain query.
        let supported = unsafe { instance.raw.get_physical_device_features(physical) };
        // Wide lines only for silhouettes wider than 1 px, sample-rate shading only for
        // `Scene::sample_shading`, independent blend only for silhouettes beside output
        // passes; everything else needs no feature.
        let features = vk::PhysicalDeviceFeatures::default()
            .wide_lines(supported.wide_lines == vk::TRUE)
            .sample_rate_shading(supported.sample_rate_shading == vk::TRUE)
            .independent_blend(supported.independent_blend == vk::TRUE);
        let create = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_features(&features);
        // SAFETY: `create` borrows locals that outlive the call; `physical` is from this instance.
        let created =
            unsafe { instance.raw.create_device(physical, &create, None) }.map_err(Error::vk("vkCreateDevice"))?;
        // SAFETY: the device was just created from this instance. The table is ash's own,
        // with the fault hooks in place only when a test enabled them (see `faults`).
        #[cfg(feature = "fault-injection")]
        let raw = unsafe { super::faults::load_device(&instance.raw, created.handle()) };
        #[cfg(not(feature = "fault-injection"))]
        let raw = created;
        // SAFETY: the family and index 0 were requested above.
        let queue = unsafe { raw.get_device_queue(queue_family, 0) };
        // SAFETY: plain queries.
        let (props, families) = unsafe {
            (
                instance.raw.get_physical_device_properties(physical),
                instance.raw.get_physical_device_queue_family_properties(physical),
            )
        };
        // SAFETY: plain query; an error (the format not supported so) means one sample only.
        let integer_color_samples = unsafe {
            instance.raw.get_physical_device_image_format_properties(
                physical,
                vk::Format::R32_UINT,
                vk::ImageType::TYPE_2D,
                vk::ImageTiling::OPTIMAL,
                vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
                vk::ImageCreateFlags::empty(),
            )
        }
        .map_or(vk::SampleCountFlags::TYPE_1, |p| p.sample_counts);
        let host_targets = if props.device_type == vk::PhysicalDeviceType::CPU {
            [
                vk::Format::R8G8B8A8_UNORM,
                vk::Format::R8G8B8A8_SRGB,
                vk::Format::R32G32B32A32_SFLOAT,
            ]
            .into_iter()
            .filter(|&f| {
                // SAFETY: plain query.
                let p = unsafe { instance.raw.get_physical_device_format_properties(physical, f) };
                p.linear_tiling_features
                    .contains(vk::FormatFeatureFlags::COLOR_ATTACHMENT)
            })
            .collect()
        } else {
            Vec::new()
        };
        // SAFETY: plain query.
        let float_blend = unsafe {
            instance
                .raw
                .get_physical_device_format_properties(physical, vk::Format::R32G32B32A32_SFLOAT)
        }
        .optimal_tiling_features
        .contains(vk::FormatFeatureFlags::COLOR_ATTACHMENT_BLEND);
        // SAFETY: plain query.
        let memory = unsafe { instance.raw.get_physical_device_memory_properties(physical) };
        let debug_utils = instance
            .validation_enabled()
            .then(|| ash::ext::debug_utils::Device::new(&instance.raw, &raw));
        let allocator = gpu_allocator::vulkan::Allocator::new(&gpu_allocator::vulkan::AllocatorCreateDesc {
            instance: instance.raw.clone(),
            device: raw.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        });
        let allocator = match allocator {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: nothing was created from `raw` yet.
                unsafe { raw.destroy_device(None) };
                return Err(Error::Internal(format!("creating the memory allocator: {e}")));
            }
        };
        Ok(Arc::new(Device {
            raw,
            queue,
            queue_family,
            limits: props.limits,
            wide_lines: features.wide_lines == vk::TRUE,
            sample_rate_shading: features.sample_rate_shading == vk::TRUE,
            independent_blend: features.independent_blend == vk::TRUE,
            float_blend,
            integer_color_samples,
            timestamp_bits: families[queue_family as usize].timestamp_valid_bits,
            host_targets,
            mappable_device_memory: mappable_device_memory(&memory),
            debug_utils,
            info,
            created: Default::default(),
            shadow_passes: Default::default(),
            allocator: std::sync::Mutex::new(Some(allocator)),
            _instance: instance.clone(),
        }))
    }

    /// The chosen device as enumerated.
    pub fn info(&self) -> &DeviceInfo {
        &self.info
    }

    /// The device's limits (what `ashade conform` reports its tolerances against).
    pub fn limits(&self) -> &vk::PhysicalDeviceLimits {
        &self.limits
    }

    /// `maxImageDimension2D`: the largest output or texture side accepted.
    pub fn max_image_dimension(&self) -> u32 {
        self.limits.max_image_dimension2_d
    }

    /// Whether a single-sample colour target of `format` is rendered where the host reads it
    /// (see `host_targets`).
    pub(crate) fn host_target(&self, format: vk::Format) -> bool {
        self.host_targets.contains(&format)
    }

    /// Whether fragments can be shaded once per sample (the `sampleRateShading` feature).
    pub fn sample_rate_shading(&self) -> bool {
        self.sample_rate_shading
    }

    /// The widest line the device draws (1 without the `wideLines` feature).
    pub fn max_line_width(&self) -> f32 {
        if self.wide_lines {
            self.limits.line_width_range[1]
        } else {
            1.0
        }
    }

    /// How many `VkDeviceMemory` blocks the allocator holds now (every buffer and image lives
    /// in one of them).
    pub fn memory_blocks(&self) -> usize {
        self.allocator
            .lock()
            .ok()
            .and_then(|a| a.as_ref().map(|a| a.generate_report().blocks.len()))
            .unwrap_or(0)
    }

    /// Gives `handle` a debug name, when validation (and so debug utils) is on.
    /// Names a newly created object for the validation layer's messages, and counts it: every
    /// object the renderer creates passes here once.
    pub(crate) fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        self.count(H::TYPE);
        let Some(du) = &self.debug_utils else { return };
        let Ok(name) = std::ffi::CString::new(name) else { return };
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // SAFETY: `handle` is a live object of this device; naming failure is harmless.
        let _ = unsafe { du.set_debug_utils_object_name(&info) };
    }
}

impl Device {
    /// Counts one more of `kind` (queue submissions count as `ObjectType::QUEUE`).
    pub(crate) fn count(&self, kind: vk::ObjectType) {
        if let Ok(mut c) = self.created.lock() {
            match c.iter_mut().find(|(k, _)| *k == kind) {
                Some(entry) => entry.1 += 1,
                None => c.push((kind, 1)),
            }
        }
    }

    /// How many objects of `kind` this device has created so far (buffers, images, pipelines,
    /// descriptor sets, ...; `ObjectType::QUEUE`: queue submissions). What tests compare with
    /// the render plan.
    pub fn created(&self, kind: vk::ObjectType) -> u64 {
        let c = self.created.lock().map(|c| c.clone()).unwrap_or_default();
        c.iter().find(|(k, _)| *k == kind).map_or(0, |(_, n)| *n)
    }

    /// How many frames so far drew their shadow maps: a frame slot keeps its atlas while no
    /// light view or caster moves, so a turntable around a static scene draws them once a slot.
    pub fn shadow_passes(&self) -> u64 {
        self.shadow_passes.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// Whether some host-visible, coherent, device-local memory type lies in the largest
/// device-local heap: the host maps the device's memory at full size (not a 256 MiB BAR).
fn mappable_device_memory(m: &vk::PhysicalDeviceMemoryProperties) -> bool {
    let heaps = &m.memory_heaps[..m.memory_heap_count as usize];
    let largest = heaps
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0);
    let wanted = vk::MemoryPropertyFlags::DEVICE_LOCAL
        | vk::MemoryPropertyFlags::HOST_VISIBLE
        | vk::MemoryPropertyFlags::HOST_COHERENT;
    m.memory_types[..m.memory_type_count as usize].iter().any(|t| {
        t.property_flags.contains(wanted) && heaps.get(t.heap_index as usize).is_some_and(|h| h.size >= largest)
    })
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: every child object holds an `Arc<Device>`, so none is alive; waiting first
        // makes sure no submitted work still uses them.
        let _ = unsafe { self.raw.device_wait_idle() };
        // The allocator's blocks are freed (vkFreeMemory) before the device goes.
        if let Ok(mut allocator) = self.allocator.lock() {
            drop(allocator.take());
        }
        // SAFETY: as above; the allocator's memory is freed.
        unsafe { self.raw.destroy_device(None) };
    }
}
