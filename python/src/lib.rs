//! `import ashade`: the renderer from Python, its images as numpy arrays.
//!
//! A [`PyRenderer`] holds one `ashade::Renderer` (device, pipelines, samplers) and the last
//! scene it prepared (its buffers), so repeated renders of a scene re-upload nothing; the
//! device works with the GIL released. Every error is an `ashade.Error` carrying the message
//! the command line prints, a Rust panic included.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use ashade::scene::{Camera, Falloff, Light, MeshSource, Object, OutputFormat};
use glam::{DMat4, DVec3};
use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyEllipsis, PySlice};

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

/// Runs `f`, turning a panic into an `ashade.Error` (a bug in ashade, never the caller's).
fn guarded<T>(f: impl FnOnce() -> ashade::Result<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result.map_err(err),
        Err(payload) => {
            let what = (payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "no message".into());
            Err(Error::new_err(format!("internal error (a bug in ashade): {what}")))
        }
    }
}

/// A fresh identity for each scene built, so a renderer knows a scene it prepared.
fn next_id() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// `array` as a contiguous list of `T` with rows of `width`, checked against the shape
/// (n, width) (or flat, when `flat_ok`); `what` names it in errors.
fn rows<'py, T: numpy::Element + Copy>(
    array: &Bound<'py, PyAny>,
    what: &str,
    width: usize,
    flat_ok: bool,
) -> PyResult<Vec<T>>
where
    for<'a> PyArrayLikeDyn<'py, T, AllowTypeChange>: FromPyObject<'a, 'py>,
{
    let a: PyArrayLikeDyn<'py, T, AllowTypeChange> = array
        .extract()
        .map_err(|_| invalid(format!("{what}: not an array of numbers")))?;
    let view = a.as_array();
    let shape = view.shape().to_vec();
    let ok = match shape[..] {
        [_, w] => w == width,
        [n] => flat_ok && n % width == 0,
        _ => false,
    };
    if !ok {
        return Err(invalid(format!(
            "{what}: shape {shape:?}, expected (n, {width}){}",
            if flat_ok { " or flat" } else { "" }
        )));
    }
    Ok(view.iter().copied().collect())
}

fn vec3(v: [f64; 3], what: &str) -> PyResult<DVec3> {
    let v = DVec3::from_array(v);
    match v.is_finite() {
        true => Ok(v),
        false => Err(invalid(format!("{what} = {v:?}: expected finite numbers"))),
    }
}

/// A triangle mesh from arrays.
#[pyclass(name = "Mesh", module = "ashade", frozen)]
struct PyMesh {
    mesh: Arc<ashade::mesh::Mesh>,
}

#[pymethods]
impl PyMesh {
    /// `positions` (n, 3) and `indices` (m, 3) or flat, any numeric dtypes; `normals` (n, 3),
    /// normalised here (a zero one, and all when None, the average of the faces' normals at
    /// its position); `uvs` (n, 2) texture coordinates; `colors` (n, 3) linear RGB per vertex,
    /// which multiplies the material's colour (glTF's COLOR_0).
    #[new]
    #[pyo3(signature = (positions, indices, normals = None, uvs = None, name = "mesh".to_string(), colors = None))]
    fn new(
        positions: &Bound<'_, PyAny>,
        indices: &Bound<'_, PyAny>,
        normals: Option<&Bound<'_, PyAny>>,
        uvs: Option<&Bound<'_, PyAny>>,
        name: String,
        colors: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyMesh> {
        let triples = |v: Vec<f32>| -> Vec<[f32; 3]> { v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect() };
        let positions = triples(rows::<f32>(positions, "positions", 3, false)?);
        let wide = rows::<i64>(indices, "indices", 3, true)?;
        let n = positions.len();
        let indices = (wide.iter())
            .map(|&i| u32::try_from(i).ok().filter(|&i| (i as usize) < n))
            .collect::<Option<Vec<u32>>>()
            .ok_or_else(|| {
                let bad = wide.iter().find(|&&i| i < 0 || i as usize >= n).copied().unwrap_or(-1);
                invalid(format!("indices: {bad} is not a vertex (the mesh has {n})"))
            })?;
        // An optional per-vertex array of `width` components, one row per position.
        let per_vertex = |a: Option<&Bound<'_, PyAny>>, what: &str, width: usize| -> PyResult<Option<Vec<f32>>> {
            let Some(a) = a else { return Ok(None) };
            let v = rows::<f32>(a, what, width, false)?;
            match v.len() / width == n {
                true => Ok(Some(v)),
                false => Err(invalid(format!("{what}: {} for {n} positions", v.len() / width))),
            }
        };
        let normals = per_vertex(normals, "normals", 3)?.map(triples);
        let texcoords = per_vertex(uvs, "uvs", 2)?.map(|v| v.chunks_exact(2).map(|c| [c[0], c[1]]).collect());
        let colors = per_vertex(colors, "colors", 3)?.map(triples);
        let mut mesh = ashade::mesh::Mesh::from_arrays(name, positions, indices, normals, texcoords);
        mesh.colors = colors;
        guarded(|| mesh.validate())?;
        Ok(PyMesh { mesh: Arc::new(mesh) })
    }

    /// A `trimesh.Trimesh`'s vertices, faces, vertex normals and, where its visual has them,
    /// texture coordinates (trimesh itself is not a dependency of ashade).
    #[staticmethod]
    fn from_trimesh(m: &Bound<'_, PyAny>) -> PyResult<PyMesh> {
        let get = |name: &str| {
            m.getattr(name)
                .map_err(|_| invalid(format!("from_trimesh: the mesh has no {name} (not a trimesh.Trimesh?)")))
        };
        let uvs = m
            .getattr("visual")
            .and_then(|v| v.getattr("uv"))
            .ok()
            .filter(|uv| !uv.is_none());
        let name = m
            .getattr("metadata")
            .and_then(|d| d.get_item("file_name"))
            .and_then(|n| n.extract::<String>())
            .unwrap_or_else(|_| "trimesh".into());
        PyMesh::new(
            &get("vertices")?,
            &get("faces")?,
            Some(&get("vertex_normals")?),
            uvs.as_ref(),
            name,
            None,
        )
    }

    /// Vertices.
    #[getter]
    fn vertices(&self) -> usize {
        self.mesh.positions.len()
    }

    /// Triangles.
    #[getter]
    fn triangles(&self) -> usize {
        self.mesh.triangle_count()
    }

    fn __repr__(&self) -> String {
        format!(
            "ashade.Mesh({:?}, {} vertices, {} triangles)",
            self.mesh.name,
            self.vertices(),
            self.triangles()
        )
    }
}

/// A mesh placed in the world, with its material and mode.
#[pyclass(name = "Object", module = "ashade", frozen)]
#[derive(Clone)]
struct PyObject {
    object: Object,
}

#[pymethods]
impl PyObject {
    /// `transform`: 4×4 object → world (row-major, numpy's layout), identity when None;
    /// `color`: c_r; `mode`: flat, gouraud, phong, blinn-phong, textured, gooch (None: the
    /// scene's default, flat).
    #[new]
    #[pyo3(signature = (mesh, transform = None, color = None, mode = None))]
    fn new(
        mesh: &PyMesh,
        transform: Option<&Bound<'_, PyAny>>,
        color: Option<[f32; 3]>,
        mode: Option<&str>,
    ) -> PyResult<PyObject> {
        let scene = ashade::Scene::lecture_sphere(2).map_err(err)?;
        let mut object = scene.objects[0].clone();
        object.source = MeshSource::File(PathBuf::from(&mesh.mesh.name));
        object.mesh = mesh.mesh.clone();
        if let Some(t) = transform {
            let m = rows::<f64>(t, "transform", 4, false)?;
            if m.len() != 16 || m.iter().any(|x| !x.is_finite()) {
                return Err(invalid("transform: expected a finite 4x4 matrix"));
            }
            // Row-major in, column-major glam: the transpose of the columns read as rows.
            object.transform = DMat4::from_cols_slice(&m).transpose();
        }
        if let Some(c) = color {
            object.material.color = c;
        }
        if let Some(m) = mode {
            let preset: ashade::shading::Preset = ashade::shading::parse_name("mode", m).map_err(invalid)?;
            object.shading = preset.shading();
            object.silhouettes = preset.silhouettes().then(Default::default);
        }
        Ok(PyObject { object })
    }
}

/// A light: `Light.directional(direction)` or `Light.point(position)`.
#[pyclass(name = "Light", module = "ashade", frozen)]
#[derive(Clone)]
struct PyLight {
    light: Light,
}

#[pymethods]
impl PyLight {
    /// A distant light; `direction` points toward it.
    #[staticmethod]
    #[pyo3(signature = (direction, color = [0.8; 3]))]
    fn directional(direction: [f64; 3], color: [f32; 3]) -> PyResult<PyLight> {
        let d = vec3(direction, "light direction")?;
        if d.length() == 0.0 {
            return Err(invalid("light direction: expected a non-zero vector"));
        }
        Ok(PyLight {
            light: Light::Directional {
                direction: d.normalize(),
                color,
            },
        })
    }

    /// A point light at `position`; `inverse_square`: c_l / d² (glTF's), else no falloff
    /// (the lecture's).
    #[staticmethod]
    #[pyo3(signature = (position, color = [0.8; 3], inverse_square = false))]
    fn point(position: [f64; 3], color: [f32; 3], inverse_square: bool) -> PyResult<PyLight> {
        Ok(PyLight {
            light: Light::Point {
                position: vec3(position, "light position")?,
                color,
                falloff: match inverse_square {
                    true => Falloff::InverseSquare { range: None },
                    false => Falloff::None,
                },
            },
        })
    }
}

/// A camera: `Camera.look_at(...)` or `Camera.orthographic(...)`.
#[pyclass(name = "Camera", module = "ashade", frozen)]
#[derive(Clone)]
struct PyCamera {
    camera: Camera,
}

#[pymethods]
impl PyCamera {
    /// A perspective camera at `eye` looking at `target`, `fov_y` degrees high.
    #[staticmethod]
    #[pyo3(signature = (eye, target, up = [0.0, 1.0, 0.0], fov_y = 45.0, near = 0.1, far = 100.0))]
    fn look_at(eye: [f64; 3], target: [f64; 3], up: [f64; 3], fov_y: f64, near: f64, far: f64) -> PyResult<PyCamera> {
        PyCamera::checked(Camera {
            eye: vec3(eye, "camera eye")?,
            target: vec3(target, "camera target")?,
            up: vec3(up, "camera up")?,
            fov_y_deg: fov_y,
            ortho: None,
            intrinsics: None,
            near,
            far,
        })
    }

    /// A pinhole camera from OpenCV intrinsics `fx, fy, cx, cy` in pixels of an image of
    /// `size` (width, height) — rendering at another size scales them — placed by `pose`, the
    /// 4×4 camera → world matrix in OpenCV's axes (x right, y down, z forward; identity when
    /// None).
    #[staticmethod]
    #[pyo3(signature = (fx, fy, cx, cy, size, pose = None, near = 0.1, far = 100.0))]
    #[allow(clippy::too_many_arguments)]
    fn intrinsics(
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        size: (u32, u32),
        pose: Option<&Bound<'_, PyAny>>,
        near: f64,
        far: f64,
    ) -> PyResult<PyCamera> {
        let pose = match pose {
            Some(p) => {
                let m = rows::<f64>(p, "pose", 4, false)?;
                if m.len() != 16 {
                    return Err(invalid("pose: expected a 4x4 matrix"));
                }
                DMat4::from_cols_slice(&m).transpose()
            }
            None => DMat4::IDENTITY,
        };
        if size.0 == 0 || size.1 == 0 {
            return Err(invalid(format!("size = {size:?}: expected a width and height > 0")));
        }
        let eye = vec3(pose.w_axis.truncate().to_array(), "pose translation")?;
        let (forward, down) = (pose.z_axis.truncate(), pose.y_axis.truncate());
        PyCamera::checked(Camera::from_intrinsics(
            [fx, fy, cx, cy],
            size,
            eye,
            forward,
            down,
            near,
            far,
        ))
    }

    /// An orthographic camera whose view is 2 `half_height` high.
    #[staticmethod]
    #[pyo3(signature = (eye, target, half_height, up = [0.0, 1.0, 0.0], near = 0.0, far = 100.0))]
    fn orthographic(
        eye: [f64; 3],
        target: [f64; 3],
        half_height: f64,
        up: [f64; 3],
        near: f64,
        far: f64,
    ) -> PyResult<PyCamera> {
        PyCamera::checked(Camera {
            eye: vec3(eye, "camera eye")?,
            target: vec3(target, "camera target")?,
            up: vec3(up, "camera up")?,
            fov_y_deg: 45.0,
            ortho: Some(half_height),
            intrinsics: None,
            near,
            far,
        })
    }
}

impl PyCamera {
    fn checked(camera: Camera) -> PyResult<PyCamera> {
        camera.validate().map_err(err)?;
        Ok(PyCamera { camera })
    }
}

/// A scene: camera, lights and objects, ready to render.
#[pyclass(name = "Scene", module = "ashade", frozen)]
#[derive(Clone)]
struct PyScene {
    scene: ashade::Scene,
    /// Who it is, for the renderer's cache of prepared scenes.
    id: u64,
}

impl PyScene {
    fn wrap(scene: ashade::Scene) -> PyScene {
        PyScene { scene, id: next_id() }
    }
}

#[pymethods]
impl PyScene {
    /// A scene of `objects` (Object or Mesh), seen by `camera` (None: framing them all, 45°)
    /// under `lights` (None: the lecture's light from (1, 1, 1)).
    #[new]
    #[pyo3(signature = (objects, camera = None, lights = None, size = (512, 512), ambient = [0.1; 3], background = [0.0; 3]))]
    fn new(
        objects: Vec<Bound<'_, PyAny>>,
        camera: Option<Bound<'_, PyCamera>>,
        lights: Option<Vec<Bound<'_, PyLight>>>,
        size: (u32, u32),
        ambient: [f32; 3],
        background: [f32; 3],
    ) -> PyResult<PyScene> {
        if objects.is_empty() {
            return Err(invalid("objects: a scene needs at least one"));
        }
        let mut scene = ashade::Scene::lecture_sphere(2).map_err(err)?;
        scene.objects = objects
            .iter()
            .map(|o| match (o.cast::<PyObject>(), o.cast::<PyMesh>()) {
                (Ok(o), _) => Ok(o.get().object.clone()),
                (_, Ok(m)) => PyObject::new(m.get(), None, None, None).map(|o| o.object),
                _ => Err(invalid("objects: each must be an ashade.Object or an ashade.Mesh")),
            })
            .collect::<PyResult<_>>()?;
        scene.size = size;
        scene.ambient = ambient;
        scene.background = background;
        if let Some(l) = lights {
            scene.lights = l.iter().map(|l| l.get().light).collect();
        }
        match camera {
            Some(c) => scene.camera = c.get().camera,
            None => scene.frame_all(),
        }
        guarded(|| scene.validate())?;
        Ok(PyScene::wrap(scene))
    }

    /// A scene file (.toml), a mesh (.obj) or a glTF 2.0 file (.gltf, .glb); files it names
    /// must lie in its folder unless `allow_outside_paths`.
    #[staticmethod]
    #[pyo3(signature = (path, allow_outside_paths = false))]
    fn load(py: Python<'_>, path: PathBuf, allow_outside_paths: bool) -> PyResult<PyScene> {
        let scene = py.detach(|| guarded(|| ashade::Scene::open(&path, allow_outside_paths)))?;
        Ok(PyScene::wrap(scene))
    }

    /// The lecture's canonical scene: a unit sphere of `stacks` stacks lit from (1, 1, 1).
    #[staticmethod]
    #[pyo3(signature = (stacks = 64))]
    fn lecture_sphere(stacks: u32) -> PyResult<PyScene> {
        Ok(PyScene::wrap(guarded(|| ashade::Scene::lecture_sphere(stacks))?))
    }

    /// This scene seen by another camera (its buffers stay the renderer's).
    fn with_camera(&self, camera: &PyCamera) -> PyScene {
        let mut s = self.clone();
        s.scene.camera = camera.camera;
        s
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

    /// The objects' names, in scene order: the id pass's values index this list.
    #[getter]
    fn objects(&self) -> Vec<String> {
        self.scene.objects.iter().map(|o| o.mesh.name.clone()).collect()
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

/// One rendered frame; each pass not asked for is None.
#[pyclass(name = "Frame", module = "ashade", frozen)]
struct PyFrame {
    /// (height, width, 3): uint8, the 8-bit colour the PNG would hold; float32, the unclamped
    /// linear colour, when rendered with `float=True`. An RGB view of the RGBA readback (a
    /// pixel's stride is 4 values): `np.ascontiguousarray` makes it dense.
    #[pyo3(get)]
    color: Option<Py<PyAny>>,
    /// float32 (height, width): distance along the view axis, +inf where nothing is drawn.
    #[pyo3(get)]
    depth: Option<Py<PyAny>>,
    /// float32 (height, width): distance from the eye along each pixel's ray, +inf where
    /// nothing is drawn.
    #[pyo3(get)]
    depth_ray: Option<Py<PyAny>>,
    /// float32 (height, width, 3): the shading normal in world space, 0 where nothing is drawn.
    #[pyo3(get)]
    normal: Option<Py<PyAny>>,
    /// uint32 (height, width): the index in the scene of the object drawn, 2**32 - 1 where none.
    #[pyo3(get)]
    id: Option<Py<PyAny>>,
    /// Device time of the frame in seconds, where the queue has timestamps.
    #[pyo3(get)]
    gpu_seconds: Option<f64>,
}

/// The passes `render` is asked for, by the names `ashade render --passes` takes.
fn parse_passes(names: &[String]) -> PyResult<Vec<ashade::Pass>> {
    (names.iter())
        .map(|n| ashade::shading::parse_name("pass", n).map_err(invalid))
        .collect()
}

/// What `render` and `plan` say of shadows: on or off (`None`: the scene's), and the map's
/// texels a side (turns them on).
type Shadowing = (Option<bool>, Option<u32>);

/// A copy of `scene` with what `render` and `plan` change: (size, mode, samples), float colour,
/// an error budget, shadows.
fn changed(
    scene: &PyScene,
    (size, mode, samples): (Option<(u32, u32)>, Option<&str>, Option<u32>),
    float: bool,
    max_error: Option<f64>,
    (shadows, shadow_map): Shadowing,
) -> PyResult<ashade::Scene> {
    let mut s = scene.scene.clone();
    let overrides = ashade::scene::Overrides {
        size,
        mode: mode
            .map(|m| ashade::shading::parse_name("mode", m))
            .transpose()
            .map_err(invalid)?,
        samples,
        shadows: shadows == Some(true),
        shadow_map,
        ..Default::default()
    };
    s.apply(&overrides).map_err(err)?;
    if shadows == Some(false) {
        s.shadows = None;
    }
    if float {
        s.output = OutputFormat::Float;
    }
    if max_error.is_some() {
        s.max_error = max_error;
    }
    // The budget chooses the maps, as the command line says.
    if let (Some(n), Some(_)) = (shadow_map, s.max_error) {
        let e = ashade::Error::limit("shadow_map", n, "nothing with max_error: the budget chooses it");
        return Err(invalid(e));
    }
    Ok(s)
}

/// The key of a prepared scene: the scene, and what `render` changed that the buffers and
/// pipelines depend on (the camera is not: a new one only rewrites uniforms).
type PreparedKey = (
    u64,
    (u32, u32),
    Option<String>,
    Option<u32>,
    bool,
    Option<u64>,
    [bool; 3],
    Shadowing,
);

/// How many prepared scenes (scene, size, mode, samples, float) a renderer keeps: a few, for
/// callers alternating between sizes or modes.
const PREPARED_KEPT: usize = 4;

/// A renderer on one Vulkan device. Create it once and reuse it.
#[pyclass(name = "Renderer", module = "ashade")]
struct PyRenderer {
    // Field order is drop order: the prepared scenes hold the device.
    /// The last few scenes prepared, most recent last (see [`PREPARED_KEPT`]).
    prepared: Vec<(PreparedKey, ashade::Prepared)>,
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
        let renderer = py.detach(|| guarded(|| ashade::Renderer::new(&desc)))?;
        Ok(PyRenderer {
            prepared: Vec::new(),
            renderer,
        })
    }

    /// Renders `scene`, with these changes to a copy of it: `size` (width, height), a `mode`
    /// (flat, gouraud, phong, blinn-phong, textured, gooch), `samples` per pixel, a `camera`;
    /// `passes` names the arrays to return: "color", "depth", "depth-ray", "normal", "id"
    /// (multisampled: colour and normal resolved, depth and id one sample's); `float`: colour
    /// as float32, unclamped; `max_error`: an error budget (RMSE) over the scene's own, chosen
    /// for the camera of the first render, as `ashade render` and `ashade batch` choose it;
    /// `shadows`: shadow maps on (True) or off (False) over the scene's own, `shadow_map` their
    /// texels a side (default 2048; turns them on). Rendering the same scene again (any
    /// camera) reuses its buffers.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (scene, size = None, mode = None, samples = None, passes = vec!["color".to_string()], float = false, camera = None, max_error = None, shadows = None, shadow_map = None))]
    fn render(
        &mut self,
        py: Python<'_>,
        scene: &PyScene,
        size: Option<(u32, u32)>,
        mode: Option<String>,
        samples: Option<u32>,
        passes: Vec<String>,
        float: bool,
        camera: Option<Bound<'_, PyCamera>>,
        max_error: Option<f64>,
        shadows: Option<bool>,
        shadow_map: Option<u32>,
    ) -> PyResult<PyFrame> {
        let want = parse_passes(&passes)?;
        let shadowing = (shadows, shadow_map);
        let mut s = changed(scene, (size, mode.as_deref(), samples), float, max_error, shadowing)?;
        if let Some(c) = camera {
            s.camera = c.get().camera;
        }
        let options = ashade::Pass::draw_options(&want);
        let outputs = [options.depth, options.normal, options.id];
        let key: PreparedKey = (
            scene.id,
            s.size,
            mode,
            samples,
            float,
            max_error.map(f64::to_bits),
            outputs,
            shadowing,
        );
        let (renderer, kept) = (&mut self.renderer, &mut self.prepared);
        let frame = py.detach(|| {
            guarded(|| {
                match kept.iter().position(|(k, _)| *k == key) {
                    Some(i) => {
                        let entry = kept.remove(i);
                        kept.push(entry);
                    }
                    None => {
                        if kept.len() >= PREPARED_KEPT {
                            kept.remove(0); // the oldest's buffers go before the new one's come
                        }
                        let prepare = ashade::PrepareOptions {
                            draw: options,
                            ..Default::default()
                        };
                        let p = renderer.prepare_with(&s, prepare)?;
                        kept.push((key, p));
                    }
                }
                let Some((_, prepared)) = kept.last_mut() else {
                    return Err(ashade::Error::Internal("no prepared scene".into()));
                };
                renderer.update(prepared, &s)?;
                renderer.draw_with(prepared, options)
            })
        })?;
        let mut frame = frame;
        let (w, h) = (frame.width as usize, frame.height as usize);
        // One copy per pass, from the readback into memory that numpy then owns: the colour
        // is the RGBA readback itself, seen through an RGB view.
        let rgb = |rgba: Bound<'_, PyAny>| -> PyResult<Py<PyAny>> {
            let rgb = rgba.get_item((PyEllipsis::get(py), PySlice::new(py, 0, 3, 1)))?;
            Ok(rgb.unbind())
        };
        let color = match (want.contains(&ashade::Pass::Color), frame.float.take()) {
            (false, _) => None,
            (true, Some(raw)) => Some(rgb(PyArray1::from_vec(py, raw.into_flattened())
                .reshape([h, w, 4])?
                .into_any())?),
            (true, None) => Some(rgb(PyArray1::from_vec(py, std::mem::take(&mut frame.rgba))
                .reshape([h, w, 4])?
                .into_any())?),
        };
        let plane = |v: Option<Vec<f32>>| -> PyResult<Option<Py<PyAny>>> {
            v.map(|d| Ok(PyArray1::from_vec(py, d).reshape([h, w])?.into_any().unbind()))
                .transpose()
        };
        let depth_ray = plane(
            want.contains(&ashade::Pass::DepthRay)
                .then(|| frame.ray_depth(&s.camera))
                .flatten(),
        )?;
        let depth = plane(
            want.contains(&ashade::Pass::Depth)
                .then(|| frame.take_view_depth(&s.camera))
                .flatten(),
        )?;
        let normal = match frame.normal {
            Some(n) => Some(PyArray1::from_vec(py, n).reshape([h, w, 3])?.into_any().unbind()),
            None => None,
        };
        let id = match frame.ids {
            Some(i) => Some(PyArray1::from_vec(py, i).reshape([h, w])?.into_any().unbind()),
            None => None,
        };
        Ok(PyFrame {
            color,
            depth,
            depth_ray,
            normal,
            id,
            gpu_seconds: frame.gpu_time.map(|t| t.as_secs_f64()),
        })
    }

    /// What rendering `scene` with these changes (as `render` takes them) creates on this
    /// device, as `ashade render --explain` prints it: a dict of the budget's choice,
    /// pipelines, uploads, the target, descriptor sets and culling, and `text`, the printout.
    #[pyo3(signature = (scene, size = None, mode = None, samples = None, passes = vec!["color".to_string()], float = false, max_error = None, shadows = None, shadow_map = None))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &mut self,
        py: Python<'py>,
        scene: &PyScene,
        size: Option<(u32, u32)>,
        mode: Option<String>,
        samples: Option<u32>,
        passes: Vec<String>,
        float: bool,
        max_error: Option<f64>,
        shadows: Option<bool>,
        shadow_map: Option<u32>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let draw = ashade::Pass::draw_options(&parse_passes(&passes)?);
        let shadowing = (shadows, shadow_map);
        let s = changed(scene, (size, mode.as_deref(), samples), float, max_error, shadowing)?;
        let renderer = &mut self.renderer;
        let options = ashade::PrepareOptions {
            draw,
            ..Default::default()
        };
        let plan = py.detach(|| guarded(|| renderer.plan(&s, options)))?;
        let d = PyDict::new(py);
        let resources = |list: &[ashade::plan::PlannedResource]| -> PyResult<Vec<Bound<'py, PyDict>>> {
            list.iter()
                .map(|r| {
                    let e = PyDict::new(py);
                    e.set_item("what", &r.what)?;
                    e.set_item("bytes", r.bytes)?;
                    e.set_item("kind", format!("{:?}", r.kind))?;
                    Ok(e)
                })
                .collect()
        };
        let pipelines: Vec<&str> = plan.pipelines.iter().map(|p| p.name.as_str()).collect();
        d.set_item("pipelines", pipelines)?;
        d.set_item("shader_modules", plan.shader_modules.clone())?;
        d.set_item("uploads", resources(&plan.uploads)?)?;
        d.set_item("upload_bytes", plan.upload_bytes())?;
        d.set_item("upload_submissions", plan.upload_submissions)?;
        d.set_item("targets", resources(&plan.targets)?)?;
        d.set_item("samplers", plan.samplers)?;
        d.set_item("descriptor_sets", plan.descriptor_sets())?;
        let culling: Vec<(String, String)> = (plan.culling.iter())
            .map(|(what, c)| (what.clone(), c.to_string()))
            .collect();
        d.set_item("culling", culling)?;
        d.set_item("budget", plan.budget.as_ref().map(|c| c.to_string()))?;
        d.set_item("samples", plan.scene().samples)?;
        d.set_item("triangles", plan.scene().triangle_count())?;
        d.set_item("text", plan.to_string())?;
        Ok(d)
    }

    /// The device's name.
    #[getter]
    fn device(&self) -> String {
        self.renderer.device().info().name.clone()
    }

    /// Runs a batch manifest (`ashade batch`; see docs/batch.md) on this renderer: its items
    /// of `shard` (\"i/n\", default all), only `items` (item numbers) when given, outputs under
    /// `out`, a record per item appended to `records` (default `out`/records.jsonl); items
    /// recorded ok whose files exist are skipped. Gives a summary dict.
    #[pyo3(signature = (manifest, out = PathBuf::from("batch-out"), records = None, shard = None, items = None))]
    fn batch<'py>(
        &mut self,
        py: Python<'py>,
        manifest: PathBuf,
        out: PathBuf,
        records: Option<PathBuf>,
        shard: Option<String>,
        items: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let shard = match shard {
            Some(s) => ashade::sequence::Shard::parse(&s).map_err(err)?,
            None => ashade::sequence::Shard::ALL,
        };
        let records = records.unwrap_or_else(|| out.join("records.jsonl"));
        self.prepared.clear(); // a batch releases each item's buffers; so does the cache's
        let renderer = &mut self.renderer;
        let summary = py.detach(|| {
            guarded(|| {
                let m = ashade::batch::Manifest::load(&manifest)?;
                let options = ashade::batch::BatchOptions {
                    shard,
                    items: items.as_deref(),
                    out: &out,
                    records: &records,
                    stop: None,
                    compression: ashade::PngCompression::default(),
                };
                ashade::batch::run(renderer, &m, options, &mut |_, _, _| {})
            })
        })?;
        let d = PyDict::new(py);
        d.set_item("items", summary.items)?;
        d.set_item("ok", summary.ok)?;
        d.set_item("failed", summary.failed)?;
        d.set_item("skipped", summary.skipped)?;
        d.set_item("seconds", summary.seconds)?;
        d.set_item("records", records)?;
        Ok(d)
    }

    /// Seconds each stage of the renderer's work took the last time it ran: instance,
    /// device, pipelines, adjacency, upload, "frame on the device" and readback (the last two:
    /// what the command line spends per frame).
    fn stage_times(&self) -> Vec<(String, f64)> {
        (self.renderer.stage_times().iter())
            .map(|(s, d)| (s.to_string(), d.as_secs_f64()))
            .collect()
    }

    /// Validation-layer (errors, warnings) so far; (0, 0) without the layer.
    fn validation_messages(&self) -> (u32, u32) {
        let log = self.renderer.validation_log();
        (log.errors(), log.warnings())
    }

    /// Runs the conformance cases whose names match the shell glob `filter` (all when None),
    /// as `ashade conform --filter` does, on this renderer's device: a list of dicts with
    /// name, status (Pass, Fail, NotSupported), detail and seconds.
    #[pyo3(signature = (filter = None))]
    fn conform<'py>(&mut self, py: Python<'py>, filter: Option<String>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let pattern = (filter.as_deref())
            .map(|f| glob::Pattern::new(f).map_err(|e| invalid(format!("filter = {f:?}: not a glob ({e})"))))
            .transpose()?;
        let cases: Vec<_> = (ashade::conform::cases().into_iter())
            .filter(|c| pattern.as_ref().is_none_or(|p| p.matches(&c.name)))
            .collect();
        let renderer = &mut self.renderer;
        let outcomes =
            py.detach(|| guarded(|| cases.iter().map(|c| c.run(renderer)).collect::<Result<Vec<_>, _>>()))?;
        (cases.iter().zip(outcomes))
            .map(|(c, o)| {
                let d = PyDict::new(py);
                d.set_item("name", &c.name)?;
                d.set_item("status", format!("{:?}", o.status))?;
                d.set_item("detail", o.detail)?;
                d.set_item("seconds", o.time.as_secs_f64())?;
                Ok(d)
            })
            .collect()
    }
}

/// A record as a dict: item, name, status, and outputs, triangles, seconds or error.
fn record_dict<'py>(py: Python<'py>, r: &ashade::batch::Record) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("item", r.item)?;
    d.set_item("name", &r.name)?;
    d.set_item("status", &r.status)?;
    if r.status == "ok" {
        d.set_item("outputs", &r.outputs)?;
        d.set_item("triangles", r.triangles)?;
        d.set_item("seconds", r.seconds)?;
    } else {
        d.set_item("error", &r.error)?;
    }
    Ok(d)
}

/// The names of a batch manifest's items, in order (an item's number is its index here).
#[pyfunction]
fn manifest_items(py: Python<'_>, manifest: PathBuf) -> PyResult<Vec<String>> {
    let m = py.detach(|| guarded(|| ashade::batch::Manifest::load(&manifest)))?;
    Ok(m.items.into_iter().map(|i| i.name).collect())
}

/// Joins the record files of a manifest's shards into `out` (JSONL), checking that every item
/// is recorded exactly once (`ashade batch --merge`); gives the records in item order.
#[pyfunction]
fn merge_records<'py>(
    py: Python<'py>,
    manifest: PathBuf,
    files: Vec<PathBuf>,
    out: PathBuf,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let records = py.detach(|| {
        guarded(|| {
            let m = ashade::batch::Manifest::load(&manifest)?;
            let records = ashade::batch::merge(&m, &files)?;
            ashade::batch::save_records(&out, &records)?;
            Ok(records)
        })
    })?;
    records.iter().map(|r| record_dict(py, r)).collect()
}

/// The CLI's `compare` figures of two 8-bit colour images (height, width, 3): max, rmse,
/// psnr and flip_mean, in [0, 1] of linear colour.
#[pyfunction]
fn compare<'py>(
    py: Python<'py>,
    actual: &Bound<'py, PyAny>,
    expected: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let image = |a: &Bound<'py, PyAny>, what: &str| -> PyResult<image::RgbImage> {
        let arr: numpy::PyReadonlyArray3<u8> = a
            .extract()
            .map_err(|_| invalid(format!("{what}: expected a uint8 array of shape (height, width, 3)")))?;
        let shape = arr.shape().to_vec();
        if shape[2] != 3 {
            return Err(invalid(format!("{what}: shape {shape:?}, expected (height, width, 3)")));
        }
        let data: Vec<u8> = arr.as_array().iter().copied().collect();
        image::RgbImage::from_raw(shape[1] as u32, shape[0] as u32, data)
            .ok_or_else(|| invalid(format!("{what}: shape {shape:?}")))
    };
    let (a, e) = (image(actual, "actual")?, image(expected, "expected")?);
    if a.dimensions() != e.dimensions() {
        return Err(invalid(format!(
            "actual is {:?}, but expected is {:?}",
            a.dimensions(),
            e.dimensions()
        )));
    }
    let stats = ashade::metrics::image_error_stats(&a, &e);
    let d = PyDict::new(py);
    d.set_item("max", stats.max)?;
    d.set_item("rmse", stats.rmse)?;
    d.set_item("psnr", stats.psnr)?;
    d.set_item("flip_mean", stats.flip_mean)?;
    Ok(d)
}

#[pymodule]
fn _ashade(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add("InvalidInput", m.py().get_type::<InvalidInput>())?;
    m.add("DeviceError", m.py().get_type::<DeviceError>())?;
    m.add("Unsupported", m.py().get_type::<Unsupported>())?;
    m.add_class::<PyMesh>()?;
    m.add_class::<PyObject>()?;
    m.add_class::<PyLight>()?;
    m.add_class::<PyCamera>()?;
    m.add_class::<PyScene>()?;
    m.add_class::<PyFrame>()?;
    m.add_class::<PyRenderer>()?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(manifest_items, m)?)?;
    m.add_function(wrap_pyfunction!(merge_records, m)?)?;
    Ok(())
}
