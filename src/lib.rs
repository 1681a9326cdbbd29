//! ashade: an offscreen Vulkan renderer, on raw `ash`, for the classic shading models of
//! Marschner & Shirley ch. 10 — and the measurements of what each one costs and how accurate
//! it is.
//!
//! The crate is the renderer; the `ashade` binary is a thin command line over it. Start with
//! [`Renderer`] and [`Scene`]:
//!
//! ```no_run
//! let scene = ashade::Scene::lecture_sphere(64)?;
//! let mut renderer = ashade::Renderer::new(&ashade::RendererDesc::from_env())?;
//! renderer.render(&scene)?.save_png("sphere.png".as_ref())?;
//! # Ok::<(), ashade::Error>(())
//! ```

#![warn(missing_docs, unsafe_op_in_unsafe_fn)]
// Every `unsafe` lives in the Vulkan layer, each block with its SAFETY line; library code
// reports errors instead of unwrapping them (tests may unwrap).
#![deny(unsafe_code)]
#![warn(clippy::undocumented_unsafe_blocks)]
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

#[macro_use]
pub mod names;
pub mod batch;
#[cfg(feature = "bench")]
pub mod bench;
pub mod budget;
pub mod conform;
mod error;
mod frame;
pub mod import;
pub mod mesh;
pub mod metrics;
pub mod passes;
pub mod paths;
pub mod reference;
mod render;
pub mod scene;
pub mod shading;
pub mod stats;
#[allow(unsafe_code)]
pub mod vk;

pub use error::{Error, Result};
pub use frame::{save_exr, save_id_png, ExrChannel, Frame, PngCompression, PngTimes};
pub use passes::Pass;
pub use render::{calibrate, plan, sequence};
pub use render::{
    Cull, CullChoice, CullReason, DrawOptions, NormalFormat, Plan, PrepareOptions, Prepared, Progress, Readback,
    Renderer, RendererDesc, SceneAnalysis, FRAMES_IN_FLIGHT,
};
pub use scene::Scene;
