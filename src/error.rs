//! The library's error type.
//!
//! Every fallible public function returns [`Result`]. Variants carry what a user needs to act
//! on the error — the file and line of a bad mesh, the value out of range, the devices that
//! were found — so the CLI can print one line and pick an exit code from [`Error::is_input`].

use std::path::PathBuf;

use ash::vk;

/// Shorthand used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong while loading a scene or rendering it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The Vulkan loader (`libvulkan.so.1`) could not be opened.
    #[error("cannot load the Vulkan loader: {0} (install libvulkan1 and mesa-vulkan-drivers, or run `make deps`)")]
    Loader(String),

    /// A Vulkan call failed.
    #[error("Vulkan call {call} failed: {result}")]
    Vulkan {
        /// The entry point that failed, e.g. `vkCreateImage`.
        call: &'static str,
        /// The result code it returned.
        result: vk::Result,
    },

    /// No physical device satisfies the renderer's needs (or the `--device` selector).
    #[error("no suitable Vulkan device{selector}; found: {found}")]
    NoDevice {
        /// ` for selector "X"` when one was given, empty otherwise.
        selector: String,
        /// One entry per physical device, with why it was rejected.
        found: String,
    },

    /// The device lacks a format, size or feature the render needs.
    #[error("device does not support {0}")]
    Unsupported(String),

    /// A mesh file is malformed.
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Mesh {
        /// The file.
        path: PathBuf,
        /// 1-based line, when the problem sits on one.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },

    /// A scene file or scene value is malformed.
    #[error("{}: {message}", path.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "scene".into()))]
    Scene {
        /// The file, when the scene came from one.
        path: Option<PathBuf>,
        /// What is wrong, with line and column where known.
        message: String,
    },

    /// A value is outside what the renderer accepts.
    #[error("{what} = {value} is out of range: {allowed}")]
    Limit {
        /// The name of the parameter.
        what: String,
        /// The value given.
        value: String,
        /// The range that is accepted.
        allowed: String,
    },

    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },

    /// Encoding or decoding an image failed.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },

    /// The user stopped a long run (Ctrl-C or SIGTERM); what is said was completed.
    #[error("interrupted: {0}")]
    Interrupted(String),

    /// A state the renderer should never reach (a bug, never user input or the device), or
    /// a measurement that failed its own check (the soak's memory growth).
    #[error("internal: {0}")]
    Internal(String),

    /// An embedded SPIR-V blob is unreadable (a build problem, never user input).
    #[error("embedded shader {name} is not valid SPIR-V: {message}")]
    Shader {
        /// The shader's file name.
        name: &'static str,
        /// What went wrong.
        message: String,
    },
}

impl Error {
    /// True when the error comes from the user's input (files, paths, values, options)
    /// rather than from the device or the system: the CLI exits 2 for these and 1 for the rest.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            Error::Mesh { .. } | Error::Scene { .. } | Error::Limit { .. } | Error::Image { .. } | Error::Io { .. }
        )
    }

    pub(crate) fn vk(call: &'static str) -> impl FnOnce(vk::Result) -> Error {
        move |result| Error::Vulkan { call, result }
    }

    /// A [`Error::Limit`] for `what` = `value`, which must lie in `allowed`.
    pub fn limit(what: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> Error {
        Error::Limit {
            what: what.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
