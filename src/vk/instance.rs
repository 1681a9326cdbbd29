//! The Vulkan instance, the validation layer and the debug-utils messenger.
//!
//! Design: [`Instance`] owns the `ash::Entry` (the dynamically loaded loader), the
//! `VkInstance` and, when validation is on (with synchronization validation and Best
//! Practices), a `VkDebugUtilsMessengerEXT`. The messenger counts every ERROR and WARNING
//! message (but those allow-listed by id in [`ALLOWED_MESSAGES`]) into a [`ValidationLog`]
//! that callers hold through an `Arc`, so it can be read *after* the device and instance are
//! gone: leaks are reported by the layer at `vkDestroyDevice`, and a test must see those too.
//!
//! Invariant: the messenger's user-data pointer points into the `Arc<ValidationLog>` this
//! struct keeps alive until after `vkDestroyDebugUtilsMessengerEXT`.

use std::ffi::{c_void, CStr};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use ash::vk;

use crate::{Error, Result};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Best Practices messages kept on purpose, by message id, with the reason. They are counted
/// apart ([`ValidationLog::allowed`]) and never fail a test; every other warning does.
pub const ALLOWED_MESSAGES: &[(&str, &str)] = &[(
    "UNASSIGNED-BestPractices-vkCreateInstance-specialuse-extension-debugging",
    "VK_EXT_debug_utils is a debugging extension: it is enabled only with validation, to count \
     the layer's messages",
)];

/// Error and warning messages (not allow-listed) from every instance of this process.
static PROCESS_MESSAGES: AtomicU32 = AtomicU32::new(0);

/// How many error and warning messages (not allow-listed) the validation layer has sent to
/// any instance of this process: what a test reads when the renderer, and with it its own
/// [`ValidationLog`], never came to be (a failure inside `Renderer::new`).
pub fn process_validation_messages() -> u32 {
    PROCESS_MESSAGES.load(Ordering::SeqCst)
}

/// How many messages of each severity the validation layer sent, and the last few texts.
#[derive(Debug, Default)]
pub struct ValidationLog {
    errors: AtomicU32,
    warnings: AtomicU32,
    allowed: AtomicU32,
    messages: Mutex<Vec<String>>,
}

impl ValidationLog {
    /// Number of ERROR-severity messages so far.
    pub fn errors(&self) -> u32 {
        self.errors.load(Ordering::SeqCst)
    }

    /// Number of WARNING-severity messages so far.
    pub fn warnings(&self) -> u32 {
        self.warnings.load(Ordering::SeqCst)
    }

    /// Number of messages whose id is in [`ALLOWED_MESSAGES`], counted in neither of the above.
    pub fn allowed(&self) -> u32 {
        self.allowed.load(Ordering::SeqCst)
    }

    /// The texts of the error and warning messages (at most the first 64).
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }

    fn record(&self, severity: vk::DebugUtilsMessageSeverityFlagsEXT, id: &str, text: String) {
        if ALLOWED_MESSAGES.iter().any(|(allowed, _)| *allowed == id) {
            self.allowed.fetch_add(1, Ordering::SeqCst);
            return;
        }
        PROCESS_MESSAGES.fetch_add(1, Ordering::SeqCst);
        if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
            self.errors.fetch_add(1, Ordering::SeqCst);
        } else {
            self.warnings.fetch_add(1, Ordering::SeqCst);
        }
        if let Ok(mut m) = self.messages.lock() {
            if m.len() < 64 {
                m.push(text);
            }
        }
    }
}

/// Called by the validation layer on any thread.
unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes a valid callback-data struct for the duration of the call, and
    // `user` is the `ValidationLog` kept alive by `Instance` until the messenger is destroyed.
    let (text, id, log) = unsafe {
        let text = if data.is_null() || (*data).p_message.is_null() {
            String::from("(no message)")
        } else {
            CStr::from_ptr((*data).p_message).to_string_lossy().into_owned()
        };
        let id = if data.is_null() || (*data).p_message_id_name.is_null() {
            String::new()
        } else {
            CStr::from_ptr((*data).p_message_id_name).to_string_lossy().into_owned()
        };
        (text, id, &*(user as *const ValidationLog))
    };
    let line = format!("[vulkan {severity:?} {kind:?}] {text}");
    if !ALLOWED_MESSAGES.iter().any(|(allowed, _)| *allowed == id) {
        eprintln!("{line}");
    }
    log.record(severity, &id, line);
    vk::FALSE
}

/// What to create the instance with.
#[derive(Clone, Debug, Default)]
pub struct InstanceDesc {
    /// Enable VK_LAYER_KHRONOS_validation and the messenger. Fails if the layer is missing.
    pub validation: bool,
}

/// An owned `VkInstance` with its loader and optional validation messenger.
pub struct Instance {
    // The loaded libvulkan; must outlive every Vulkan call.
    _entry: ash::Entry,
    pub(crate) raw: ash::Instance,
    debug_utils: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    log: Arc<ValidationLog>,
}

impl Instance {
    /// Loads the Vulkan loader and creates an instance (Vulkan 1.1).
    pub fn new(desc: &InstanceDesc) -> Result<Arc<Instance>> {
        // SAFETY: loading libvulkan runs its initialisers; the loader is a trusted system library.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::Loader(e.to_string()))?;

        let mut layers: Vec<*const i8> = Vec::new();
        let mut extensions: Vec<*const i8> = Vec::new();
        if desc.validation {
            // SAFETY: plain query, no pointers retained.
            let available = unsafe { entry.enumerate_instance_layer_properties() }
                .map_err(Error::vk("vkEnumerateInstanceLayerProperties"))?;
            let found = available
                .iter()
                .any(|l| l.layer_name_as_c_str().ok() == Some(VALIDATION_LAYER));
            if !found {
                return Err(Error::Unsupported(
                    "validation was asked for but VK_LAYER_KHRONOS_validation is not installed \
                     (apt-get install vulkan-validationlayers)"
                        .into(),
                ));
            }
            layers.push(VALIDATION_LAYER.as_ptr());
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }

        let app_name = c"ashade";
        let app = vk::ApplicationInfo::default()
            .application_name(app_name)
            .application_version(1)
            .engine_name(app_name)
            .api_version(vk::API_VERSION_1_1);

        let log = Arc::new(ValidationLog::default());
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::ERROR | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(on_message))
            .user_data(Arc::as_ptr(&log) as *mut c_void);
        // Synchronization validation catches missing barriers, which plain validation does not;
        // Best Practices flags what is legal but wasteful (small allocations, say).
        let enables = [
            vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION,
            vk::ValidationFeatureEnableEXT::BEST_PRACTICES,
        ];
        let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);

        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        if desc.validation {
            // Chained so that messages from vkCreateInstance/vkDestroyInstance are counted too.
            info = info.push_next(&mut messenger_info).push_next(&mut features);
        }
        // SAFETY: every pointer in `info` borrows locals that outlive this call.
        let raw = unsafe { entry.create_instance(&info, None) }.map_err(Error::vk("vkCreateInstance"))?;

        let debug_utils = if desc.validation {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &raw);
            // SAFETY: `messenger_info` is valid; the user-data pointer is kept alive by `log`.
            match unsafe { loader.create_debug_utils_messenger(&messenger_info, None) } {
                Ok(m) => Some((loader, m)),
                Err(e) => {
                    // SAFETY: nothing was created from `raw` yet.
                    unsafe { raw.destroy_instance(None) };
                    return Err(Error::Vulkan {
                        call: "vkCreateDebugUtilsMessengerEXT",
                        result: e,
                    });
                }
            }
        } else {
            None
        };

        Ok(Arc::new(Instance {
            _entry: entry,
            raw,
            debug_utils,
            log,
        }))
    }

    /// The validation counters, readable after this instance is dropped.
    pub fn validation_log(&self) -> Arc<ValidationLog> {
        self.log.clone()
    }

    /// Whether the validation layer is active (and debug names are worth setting).
    pub fn validation_enabled(&self) -> bool {
        self.debug_utils.is_some()
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: every child (devices) holds an `Arc<Instance>`, so none is alive here.
        unsafe {
            if let Some((loader, messenger)) = self.debug_utils.take() {
                #[cfg(feature = "fault-injection")]
                super::faults::error_at_exit(&loader);
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.raw.destroy_instance(None);
        }
    }
}
