//! Injected Vulkan faults: the tests' way to make a driver call fail on purpose, one call
//! site at a time, and check that each failure is reported and everything is released.
//!
//! Design: when injection is [`enable`]d before a device is created, that device's function
//! table (`ash::Device::load_with`) points the fallible entry points listed below at hooks.
//! While [`arm`]ed, each hook counts its call; the k-th call returns an error instead of
//! reaching the driver, every other call goes through unchanged. The error is one the
//! specification lists for that command:
//! - `ERROR_OUT_OF_DEVICE_MEMORY` for creation, allocation, binding, recording and resets;
//! - `ERROR_DEVICE_LOST` for submission, fence waits and query results;
//! - `ERROR_MEMORY_MAP_FAILED` for mapping.
//!
//! Calls whose results are ignored by design (`vkDeviceWaitIdle` at teardown) and calls that
//! cannot fail are not hooked. The driver's own pointers are process-wide, so injection
//! serves one driver per process: the fault tests' and the CLI's (`ASHADE_FAULT=vk-call:K`)
//! case. Without [`enable`], tables are loaded exactly as `ash::Device::load` loads them.

use std::ffi::{c_void, CStr};
use std::ptr;
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, Ordering};
use std::sync::Mutex;

use ash::vk;

/// The tests' fault switch (only in builds with the `fault-injection` feature):
/// - `validation-error-at-exit`: the messenger receives one ERROR message as the instance is
///   destroyed, after every device — what a leak report at teardown looks like, for the tests
///   that check a path counts the messages that arrive last;
/// - `vk-call:K`: the K-th fallible Vulkan call fails;
/// - `shading-TERM-xF`, e.g. `shading-ambient-x2`: the GPU path uploads one shading term scaled (`ashade conform`'s
///   broken-renderer test).
pub const FAULT_ENV: &str = "ASHADE_FAULT";

/// Whether `ASHADE_FAULT` names `fault`.
pub fn asked(fault: &str) -> bool {
    std::env::var(FAULT_ENV).is_ok_and(|v| v == fault)
}

/// `validation-error-at-exit`: one ERROR message sent through `loader`'s messenger, called
/// as the instance is destroyed.
pub(super) fn error_at_exit(loader: &ash::ext::debug_utils::Instance) {
    if !asked("validation-error-at-exit") {
        return;
    }
    let data = vk::DebugUtilsMessengerCallbackDataEXT::default()
        .message_id_name(c"ashade-injected-fault")
        .message(c"an error injected at instance destruction (ASHADE_FAULT)");
    // SAFETY: `data` borrows two static strings; the caller's messenger is still alive.
    unsafe {
        loader.submit_debug_utils_message(
            vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION,
            &data,
        );
    }
}

static ENABLED: AtomicBool = AtomicBool::new(false);
static ARMED: AtomicBool = AtomicBool::new(false);
/// Hooked calls since [`arm`].
static CALLS: AtomicU64 = AtomicU64::new(0);
/// The call (1-based) to fail; 0: none, count only.
static FAIL_AT: AtomicU64 = AtomicU64::new(0);
/// The entry point the armed fault failed, once it has.
static FAILED: Mutex<Option<&'static str>> = Mutex::new(None);

/// Routes the fallible entry points of devices created from now on through the hooks.
pub fn enable() {
    ENABLED.store(true, Ordering::SeqCst);
}

/// Starts counting hooked calls, and makes the `k`-th one fail (`k` = 0: count only).
pub fn arm(k: u64) {
    CALLS.store(0, Ordering::SeqCst);
    FAIL_AT.store(k, Ordering::SeqCst);
    if let Ok(mut f) = FAILED.lock() {
        *f = None;
    }
    ARMED.store(true, Ordering::SeqCst);
}

/// What an armed run saw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FaultReport {
    /// Hooked calls made while armed.
    pub calls: u64,
    /// The entry point that was made to fail, if the run reached the k-th call.
    pub failed: Option<&'static str>,
}

/// Stops counting (later calls all go through) and reports what the armed run saw.
pub fn disarm() -> FaultReport {
    ARMED.store(false, Ordering::SeqCst);
    FaultReport {
        calls: CALLS.load(Ordering::SeqCst),
        failed: FAILED.lock().ok().and_then(|f| *f),
    }
}

/// Whether the hooked call to `name` now in progress is the one to fail.
fn fail_now(name: &'static str) -> bool {
    if !ARMED.load(Ordering::SeqCst) {
        return false;
    }
    let n = CALLS.fetch_add(1, Ordering::SeqCst) + 1;
    if n != FAIL_AT.load(Ordering::SeqCst) {
        return false;
    }
    if let Ok(mut f) = FAILED.lock() {
        *f = Some(name);
    }
    true
}

/// One hook per entry point: a module holding the driver's pointer and the hook itself,
/// which has the entry point's exact signature (ash's `PFN_vk*`).
macro_rules! hooks {
    ($($name:literal => $fault:ident, fn $hook:ident($($arg:ident: $ty:ty),* $(,)?);)*) => {
        $(
            mod $hook {
                use super::*;
                pub(super) static REAL: AtomicPtr<c_void> = AtomicPtr::new(ptr::null_mut());
                pub(super) unsafe extern "system" fn hook($($arg: $ty),*) -> vk::Result {
                    if fail_now($name) {
                        return vk::Result::$fault;
                    }
                    // SAFETY: REAL holds the driver's pointer for this very entry point (the
                    // hook is only handed out once it is stored), so the signature matches.
                    unsafe {
                        let real: unsafe extern "system" fn($($ty),*) -> vk::Result =
                            std::mem::transmute(REAL.load(Ordering::SeqCst));
                        real($($arg),*)
                    }
                }
            }
        )*

        /// The hook for the entry point `name` whose driver pointer is `real`, or `real`
        /// itself when the entry point is not hooked (or the driver lacks it).
        fn hooked(name: &CStr, real: *const c_void) -> *const c_void {
            if real.is_null() {
                return real;
            }
            $(
                if name.to_bytes() == $name.as_bytes() {
                    $hook::REAL.store(real as *mut c_void, Ordering::SeqCst);
                    return $hook::hook as *const c_void;
                }
            )*
            real
        }

        /// Every hooked entry point's name.
        pub const HOOKED: &[&str] = &[$($name),*];
    };
}

type Alloc = *const vk::AllocationCallbacks<'static>;

hooks! {
    "vkCreateBuffer" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_buffer(d: vk::Device, i: *const vk::BufferCreateInfo<'static>, a: Alloc, o: *mut vk::Buffer);
    "vkCreateImage" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_image(d: vk::Device, i: *const vk::ImageCreateInfo<'static>, a: Alloc, o: *mut vk::Image);
    "vkAllocateMemory" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn allocate_memory(d: vk::Device, i: *const vk::MemoryAllocateInfo<'static>, a: Alloc, o: *mut vk::DeviceMemory);
    "vkMapMemory" => ERROR_MEMORY_MAP_FAILED,
        fn map_memory(d: vk::Device, m: vk::DeviceMemory, off: vk::DeviceSize, size: vk::DeviceSize,
            f: vk::MemoryMapFlags, o: *mut *mut c_void);
    "vkBindBufferMemory" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn bind_buffer_memory(d: vk::Device, b: vk::Buffer, m: vk::DeviceMemory, off: vk::DeviceSize);
    "vkBindImageMemory" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn bind_image_memory(d: vk::Device, i: vk::Image, m: vk::DeviceMemory, off: vk::DeviceSize);
    "vkCreateImageView" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_image_view(d: vk::Device, i: *const vk::ImageViewCreateInfo<'static>, a: Alloc, o: *mut vk::ImageView);
    "vkCreateSampler" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_sampler(d: vk::Device, i: *const vk::SamplerCreateInfo<'static>, a: Alloc, o: *mut vk::Sampler);
    "vkCreateRenderPass" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_render_pass(d: vk::Device, i: *const vk::RenderPassCreateInfo<'static>, a: Alloc, o: *mut vk::RenderPass);
    "vkCreateFramebuffer" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_framebuffer(d: vk::Device, i: *const vk::FramebufferCreateInfo<'static>, a: Alloc, o: *mut vk::Framebuffer);
    "vkCreateShaderModule" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_shader_module(d: vk::Device, i: *const vk::ShaderModuleCreateInfo<'static>, a: Alloc,
            o: *mut vk::ShaderModule);
    "vkCreatePipelineLayout" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_pipeline_layout(d: vk::Device, i: *const vk::PipelineLayoutCreateInfo<'static>, a: Alloc,
            o: *mut vk::PipelineLayout);
    "vkCreateGraphicsPipelines" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_graphics_pipelines(d: vk::Device, c: vk::PipelineCache, n: u32,
            i: *const vk::GraphicsPipelineCreateInfo<'static>, a: Alloc, o: *mut vk::Pipeline);
    "vkCreateDescriptorSetLayout" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_descriptor_set_layout(d: vk::Device, i: *const vk::DescriptorSetLayoutCreateInfo<'static>, a: Alloc,
            o: *mut vk::DescriptorSetLayout);
    "vkCreateDescriptorPool" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_descriptor_pool(d: vk::Device, i: *const vk::DescriptorPoolCreateInfo<'static>, a: Alloc,
            o: *mut vk::DescriptorPool);
    "vkAllocateDescriptorSets" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn allocate_descriptor_sets(d: vk::Device, i: *const vk::DescriptorSetAllocateInfo<'static>,
            o: *mut vk::DescriptorSet);
    "vkCreateCommandPool" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_command_pool(d: vk::Device, i: *const vk::CommandPoolCreateInfo<'static>, a: Alloc,
            o: *mut vk::CommandPool);
    "vkAllocateCommandBuffers" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn allocate_command_buffers(d: vk::Device, i: *const vk::CommandBufferAllocateInfo<'static>,
            o: *mut vk::CommandBuffer);
    "vkBeginCommandBuffer" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn begin_command_buffer(c: vk::CommandBuffer, i: *const vk::CommandBufferBeginInfo<'static>);
    "vkEndCommandBuffer" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn end_command_buffer(c: vk::CommandBuffer);
    "vkResetCommandPool" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn reset_command_pool(d: vk::Device, p: vk::CommandPool, f: vk::CommandPoolResetFlags);
    "vkCreateFence" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_fence(d: vk::Device, i: *const vk::FenceCreateInfo<'static>, a: Alloc, o: *mut vk::Fence);
    "vkResetFences" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn reset_fences(d: vk::Device, n: u32, f: *const vk::Fence);
    "vkWaitForFences" => ERROR_DEVICE_LOST,
        fn wait_for_fences(d: vk::Device, n: u32, f: *const vk::Fence, all: vk::Bool32, timeout: u64);
    "vkQueueSubmit" => ERROR_DEVICE_LOST,
        fn queue_submit(q: vk::Queue, n: u32, s: *const vk::SubmitInfo<'static>, f: vk::Fence);
    "vkCreateQueryPool" => ERROR_OUT_OF_DEVICE_MEMORY,
        fn create_query_pool(d: vk::Device, i: *const vk::QueryPoolCreateInfo<'static>, a: Alloc,
            o: *mut vk::QueryPool);
    "vkGetQueryPoolResults" => ERROR_DEVICE_LOST,
        fn get_query_pool_results(d: vk::Device, p: vk::QueryPool, first: u32, n: u32, size: usize,
            data: *mut c_void, stride: vk::DeviceSize, f: vk::QueryResultFlags);
}

/// The function table of `device`: as `ash::Device::load` makes it, but with the hooks in
/// place when injection is enabled.
///
/// # Safety
/// `device` must be a live device created from `instance`.
pub(crate) unsafe fn load_device(instance: &ash::Instance, device: vk::Device) -> ash::Device {
    let get = instance.fp_v1_0().get_device_proc_addr;
    let enabled = ENABLED.load(Ordering::SeqCst);
    // SAFETY: the caller's contract; each name is a NUL-terminated entry-point name.
    unsafe {
        ash::Device::load_with(
            |name| {
                let real = get(device, name.as_ptr()).map_or(ptr::null(), |f| f as *const c_void);
                if enabled {
                    hooked(name, real)
                } else {
                    real
                }
            },
            device,
        )
    }
}

/// `ASHADE_FAULT=vk-call:K`: enable injection and fail the K-th hooked call of this process
/// (K = 0: count only), for the CLI's fault sweep. Other `ASHADE_FAULT` values are left to
/// their own readers.
pub fn arm_from_env() {
    let Ok(v) = std::env::var(FAULT_ENV) else {
        return;
    };
    if let Some(k) = v.strip_prefix("vk-call:").and_then(|k| k.parse().ok()) {
        enable();
        arm(k);
    }
}

/// Where the CLI writes what an armed run saw (`ASHADE_FAULT_REPORT`), for the sweep.
pub const REPORT_ENV: &str = "ASHADE_FAULT_REPORT";

/// With injection armed from the environment and `ASHADE_FAULT_REPORT=FILE`, writes the
/// hooked call count and the failed entry point to FILE as `calls=N failed=NAME|-`.
pub fn report_to_env_file() {
    if !ARMED.load(Ordering::SeqCst) {
        return;
    }
    let r = disarm();
    if let Some(path) = std::env::var_os(REPORT_ENV) {
        let _ = std::fs::write(path, format!("calls={} failed={}\n", r.calls, r.failed.unwrap_or("-")));
    }
}
