//! Collects the Khronos validation layer's messages so tests can fail on any.

use std::ffi::{c_void, CStr};
use std::sync::{Arc, Mutex};

use ash::vk;

/// Whether to load `VK_LAYER_KHRONOS_validation`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Validation {
    /// On in debug builds when the layer is installed, off in release builds.
    Auto,
    /// Always on; creating a context fails when the layer is missing.
    Required,
    /// Never loaded.
    Off,
}

impl Validation {
    /// `MATMIP_VALIDATION=1|0` overrides `Auto`.
    pub(crate) fn wanted(self) -> bool {
        match self {
            Validation::Required => true,
            Validation::Off => false,
            Validation::Auto => match std::env::var("MATMIP_VALIDATION").ok().as_deref() {
                Some("1") | Some("on") => true,
                Some("0") | Some("off") => false,
                _ => cfg!(debug_assertions),
            },
        }
    }
}

/// The validation messages (warnings and errors) reported so far. Shared with
/// the context, it outlives it so that leak reports at teardown are seen too.
#[derive(Clone, Default, Debug)]
pub struct ValidationLog(Arc<Mutex<Vec<String>>>);

impl ValidationLog {
    /// A copy of every message reported so far.
    pub fn messages(&self) -> Vec<String> {
        self.0.lock().map(|m| m.clone()).unwrap_or_default()
    }
}

/// Severity and type filter of the messenger.
pub(crate) fn messenger_info(log: &ValidationLog) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_message))
        .user_data(Arc::as_ptr(&log.0) as *mut c_void)
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // Never unwind into the Vulkan loader.
    let _ = std::panic::catch_unwind(|| {
        if data.is_null() || user.is_null() {
            return;
        }
        // SAFETY: the loader passes a valid callback record; `user` is the
        // log's mutex, kept alive by the context until the messenger is gone.
        let (data, log) = unsafe { (&*data, &*(user as *const Mutex<Vec<String>>)) };
        let text = if data.p_message.is_null() {
            String::from("(no message)")
        } else {
            unsafe { CStr::from_ptr(data.p_message) }
                .to_string_lossy()
                .into_owned()
        };
        let message = format!("[{severity:?} {kind:?}] {text}");
        eprintln!("matmip: vulkan: {message}");
        if let Ok(mut messages) = log.lock() {
            messages.push(message);
        }
    });
    vk::FALSE
}
