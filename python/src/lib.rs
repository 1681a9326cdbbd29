//! `import ashade`: the renderer from Python, its images as numpy arrays.
//!
//! A [`PyRenderer`] holds one `ashade::Renderer` (device, pipelines, samplers), so repeated
//! renders reuse everything that can be; the device works with the GIL released. Every
//! error is an `ashade.Error` carrying the message the command line prints.

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

pyo3::create_exception!(
    _ashade,
    Error,
    PyException,
    "An ashade error: bad input, or a device failure."
);

pyo3::create_exception!(
    _ashade,
    InvalidInput,
    Error,
    "A bad scene, file, mesh or value (the CLI's exit 2)."
);
pyo3::create_exception!(
    _ashade,
    DeviceError,
    Error,
    "The Vulkan loader, device or driver failed."
);
pyo3::create_exception!(
    _ashade,
    Unsupported,
    Error,
    "The device lacks what was asked (a sample count, a feature)."
);

/// The exception for `e`, by kind, with the message the CLI prints.
fn err(e: ashade::Error) -> PyErr {
    let message = e.to_string();
    match e {
        e if e.is_input() => InvalidInput::new_err(message),
        ashade::Error::Unsupported(_) => Unsupported::new_err(message),
        ashade::Error::Loader(_)
        | ashade::Error::Vulkan { .. }
        | ashade::Error::NoDevice { .. }
        | ashade::Error::Shader { .. } => DeviceError::new_err(message),
        _ => Error::new_err(message),
    }
}

fn invalid(message: impl std::fmt::Display) -> PyErr {
    InvalidInput::new_err(message.to_string())
}

/// A scene: camera, lights and objects, ready to render.
#[pyclass(name = "Scene", module = "ashade")]
#[derive(Clone)]
struct PyScene {
    scene: ashade::Scene,
}

#[pymethods]
impl PyScene {
    /// A scene file (.toml), a mesh (.obj) or a glTF 2.0 file (.gltf, .glb); files it names
    /// must lie in its folder unless `allow_outside_paths`.
    #[staticmethod]
    #[pyo3(signature = (path, allow_outside_paths = false))]
    fn load(py: Python<'_>, path: PathBuf, allow_outside_paths: bool) -> PyResult<PyScene> {
        let scene = py
            .detach(|| ashade::Scene::open(&path, allow_outside_paths))
            .map_err(err)?;
        Ok(PyScene { scene })
    }

    /// The lecture's canonical scene: a unit sphere of `stacks` stacks lit from (1, 1, 1).
    #[staticmethod]
    #[pyo3(signature = (stacks = 64))]
    fn lecture_sphere(stacks: u32) -> PyResult<PyScene> {
        Ok(PyScene {
            scene: ashade::Scene::lecture_sphere(stacks).map_err(err)?,
        })
    }

    /// The output size, (width, height).
    #[getter]
    fn size(&self) -> (u32, u32) {
        self.scene.size
    }

    /// How many triangles the scene draws.
    #[getter]
    fn triangles(&self) -> usize {
        self.scene.triangle_count()
    }

    /// What loading noticed and went on without (one line each).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.scene.warnings.clone()
    }

    fn __repr__(&self) -> String {
        let (w, h) = self.scene.size;
        format!(
            "ashade.Scene({} objects, {} triangles, {w}x{h})",
            self.scene.objects.len(),
            self.scene.triangle_count()
        )
    }
}

/// One rendered frame.
#[pyclass(name = "Frame", module = "ashade")]
struct PyFrame {
    /// uint8 (height, width, 3): the 8-bit colour the PNG would hold; None without the
    /// "color" pass.
    #[pyo3(get)]
    color: Option<Py<PyAny>>,
    /// float32 (height, width): distance along the view axis, +inf where nothing is drawn;
    /// None without the "depth" pass.
    #[pyo3(get)]
    depth: Option<Py<PyAny>>,
    /// Device time of the frame in seconds, where the queue has timestamps.
    #[pyo3(get)]
    gpu_seconds: Option<f64>,
}

/// A renderer on one Vulkan device. Create it once and reuse it.
#[pyclass(name = "Renderer", module = "ashade")]
struct PyRenderer {
    renderer: ashade::Renderer,
}

#[pymethods]
impl PyRenderer {
    /// `device`: an index or a name substring (default: the best device, or ASHADE_DEVICE);
    /// `validation`: the Vulkan validation layer (also ASHADE_VALIDATION=1).
    #[new]
    #[pyo3(signature = (device = None, validation = false))]
    fn new(py: Python<'_>, device: Option<String>, validation: bool) -> PyResult<PyRenderer> {
        let mut desc = ashade::RendererDesc::from_env();
        if let Some(d) = device {
            desc.device = ashade::vk::DeviceSelector::parse(d.trim());
        }
        desc.validation |= validation;
        let renderer = py.detach(|| ashade::Renderer::new(&desc)).map_err(err)?;
        Ok(PyRenderer { renderer })
    }

    /// Renders `scene`, with these changes to a copy of it: `size` (width, height), a `mode`
    /// (flat, gouraud, phong, blinn-phong, textured, gooch), `samples` per pixel; `passes`
    /// names the arrays to return: "color", "depth" (one sample per pixel).
    #[pyo3(signature = (scene, size = None, mode = None, samples = None, passes = vec!["color".to_string()]))]
    fn render(
        &mut self,
        py: Python<'_>,
        scene: &PyScene,
        size: Option<(u32, u32)>,
        mode: Option<&str>,
        samples: Option<u32>,
        passes: Vec<String>,
    ) -> PyResult<PyFrame> {
        let (mut color, mut depth) = (false, false);
        for p in &passes {
            match p.as_str() {
                "color" => color = true,
                "depth" => depth = true,
                other => return Err(invalid(format!("pass {other:?}: expected one of color, depth"))),
            }
        }
        let mut s = scene.scene.clone();
        let overrides = ashade::scene::Overrides {
            size,
            mode: mode
                .map(|m| ashade::shading::parse_name("mode", m))
                .transpose()
                .map_err(invalid)?,
            samples,
            ..Default::default()
        };
        s.apply(&overrides).map_err(err)?;
        let renderer = &mut self.renderer;
        let options = ashade::DrawOptions {
            depth,
            ..Default::default()
        };
        let frame = py
            .detach(|| {
                let prepared = renderer.prepare(&s)?;
                renderer.draw_with(&prepared, options)
            })
            .map_err(err)?;
        let (w, h) = (frame.width as usize, frame.height as usize);
        // One copy per pass, from the readback into memory that numpy then owns.
        let color = match color {
            true => {
                let rgb = ashade::metrics::rgba_to_rgb(&frame.rgba);
                Some(PyArray1::from_vec(py, rgb).reshape([h, w, 3])?.into_any().unbind())
            }
            false => None,
        };
        let depth = match frame.view_depth(&s.camera) {
            Some(d) => Some(PyArray1::from_vec(py, d).reshape([h, w])?.into_any().unbind()),
            None => None,
        };
        Ok(PyFrame {
            color,
            depth,
            gpu_seconds: frame.gpu_time.map(|t| t.as_secs_f64()),
        })
    }

    /// The device's name.
    #[getter]
    fn device(&self) -> String {
        self.renderer.device().info().name.clone()
    }

    /// Validation-layer (errors, warnings) so far; (0, 0) without the layer.
    fn validation_messages(&self) -> (u32, u32) {
        let log = self.renderer.validation_log();
        (log.errors(), log.warnings())
    }
}

#[pymodule]
fn _ashade(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add("InvalidInput", m.py().get_type::<InvalidInput>())?;
    m.add("DeviceError", m.py().get_type::<DeviceError>())?;
    m.add("Unsupported", m.py().get_type::<Unsupported>())?;
    m.add_class::<PyScene>()?;
    m.add_class::<PyFrame>()?;
    m.add_class::<PyRenderer>()?;
    Ok(())
}
