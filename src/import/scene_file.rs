//! The TOML scene file: parsing, defaults, and errors with line and column.
//!
//! Unknown keys are errors (a misspelt key must not be silently ignored). Mesh paths are
//! relative to the scene file's folder.

use std::path::Path;
use std::sync::Arc;

use glam::{DMat4, DQuat, DVec3, EulerRot};
use serde::Deserialize;
use toml::Spanned;

use crate::mesh;
use crate::paths::PathPolicy;
use crate::scene::{
    apply_mtl, build_mesh, Camera, Falloff, Gooch, Light, Material, MeshSource, Object, OutputFormat, Scene, Texture,
    MAX_LIGHTS,
};
use crate::shading::{Preset, Silhouettes};
use crate::{Error, Result};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    mode: Option<Spanned<String>>,
    ambient: Option<[f32; 3]>,
    #[serde(default)]
    output: OutputFile,
    camera: CameraFile,
    #[serde(default)]
    light: Vec<LightFile>,
    #[serde(default)]
    object: Vec<ObjectFile>,
    shadows: Option<ShadowsFile>,
}

/// `shadows = true`, or `[shadows]` with `map` (texels a side) and `kernel` (PCF taps a side).
#[derive(Deserialize)]
#[serde(untagged)]
enum ShadowsFile {
    On(bool),
    Table(ShadowsTable),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ShadowsTable {
    map: Option<u32>,
    kernel: Option<u32>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct OutputFile {
    size: Option<Spanned<[u32; 2]>>,
    background: Option<[f32; 3]>,
    srgb: Option<bool>,
    samples: Option<u32>,
    sample_shading: Option<bool>,
    max_error: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    eye: [f64; 3],
    target: [f64; 3],
    up: Option<[f64; 3]>,
    fov_y: Option<f64>,
    ortho: Option<f64>,
    near: Option<f64>,
    far: Option<f64>,
    fx: Option<f64>,
    fy: Option<f64>,
    cx: Option<f64>,
    cy: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "lowercase")]
enum LightFile {
    Directional {
        direction: [f64; 3],
        color: Option<[f32; 3]>,
        cast_shadows: Option<bool>,
    },
    Point {
        position: [f64; 3],
        color: Option<[f32; 3]>,
        falloff: Option<FalloffFile>,
        range: Option<f64>,
        cast_shadows: Option<bool>,
    },
    Spot {
        position: [f64; 3],
        direction: [f64; 3],
        inner_cone: Option<f64>,
        outer_cone: Option<f64>,
        color: Option<[f32; 3]>,
        falloff: Option<FalloffFile>,
        range: Option<f64>,
        cast_shadows: Option<bool>,
    },
}

impl LightFile {
    fn cast_shadows(&self) -> Option<bool> {
        match self {
            LightFile::Directional { cast_shadows, .. }
            | LightFile::Point { cast_shadows, .. }
            | LightFile::Spot { cast_shadows, .. } => *cast_shadows,
        }
    }
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "kebab-case")]
enum FalloffFile {
    None,
    InverseSquare,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectFile {
    mesh: Spanned<String>,
    stacks: Option<Spanned<u32>>,
    translate: Option<[f64; 3]>,
    rotate: Option<[f64; 3]>,
    scale: Option<[f64; 3]>,
    spin: Option<[f64; 3]>,
    mode: Option<Spanned<String>>,
    silhouettes: Option<SilhouettesFile>,
    material: Option<MaterialFile>,
    double_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum SilhouettesFile {
    On(bool),
    Styled(SilhouetteStyle),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SilhouetteStyle {
    width: Option<f32>,
    color: Option<[f32; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GoochFile {
    b: Option<f32>,
    y: Option<f32>,
    alpha: Option<f32>,
    beta: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MaterialFile {
    color: Option<[f32; 3]>,
    specular: Option<[f32; 3]>,
    shininess: Option<f32>,
    emissive: Option<[f32; 3]>,
    texture: Option<String>,
    gooch: Option<GoochFile>,
}

fn v3(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

/// 1-based line and column of byte `offset` in `text`.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

pub(crate) fn load(path: &Path, policy: &PathPolicy) -> Result<Scene> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let l = Loader {
        path,
        text: &text,
        policy,
    };
    let file: SceneFile = toml::from_str(&text).map_err(|e| {
        let located = e.span().map(|s| line_col(&text, s.start));
        let msg = e.message().trim().replace('\n', " ");
        l.err(match located {
            Some((line, col)) => format!("line {line}, column {col}: {msg}"),
            None => msg,
        })
    })?;
    let scene_mode = l.mode(file.mode.as_ref(), Preset::Flat)?;
    let mut scene = Scene::default();
    let c = &file.camera;
    let d = Camera::look_at(v3(c.eye), v3(c.target));
    scene.camera = Camera {
        up: c.up.map_or(d.up, v3),
        fov_y_deg: c.fov_y.unwrap_or(d.fov_y_deg),
        ortho: c.ortho,
        near: c.near.unwrap_or(d.near),
        far: c.far.unwrap_or(d.far),
        ..d
    };
    if let Some(a) = file.ambient {
        scene.ambient = a;
    }
    l.output(&file.output, &mut scene)?;
    // Intrinsics are in pixels of the file's output size (another --size scales them).
    match (c.fx, c.fy, c.cx, c.cy) {
        (Some(fx), Some(fy), Some(cx), Some(cy)) => {
            let cam = &scene.camera;
            let (forward, down) = (cam.target - cam.eye, -cam.basis().1);
            scene.camera =
                Camera::from_intrinsics([fx, fy, cx, cy], scene.size, cam.eye, forward, down, cam.near, cam.far);
        }
        (None, None, None, None) => {}
        _ => return Err(l.err("[camera]: fx, fy, cx and cy go together (OpenCV intrinsics, in pixels)".into())),
    }
    if !file.light.is_empty() {
        scene.lights = l.lights(&file.light)?;
    }
    scene.shadows = shadows(&file);
    // Objects naming the same mesh share one copy (uploaded once).
    let mut meshes: Vec<(MeshSource, Arc<mesh::Mesh>, Option<mesh::ObjMaterial>)> = Vec::new();
    let asked_mode = file.mode.is_some().then_some(scene_mode);
    for (k, o) in file.object.iter().enumerate() {
        if is_gltf(o.mesh.get_ref()) {
            let objects = l.gltf_objects(k, o, asked_mode, &mut scene.warnings)?;
            scene.objects.extend(objects);
            continue;
        }
        let object = l.object(k, o, scene_mode, &mut meshes, &mut scene.warnings)?;
        scene.objects.push(object);
    }
    scene.fill_missing_textures();
    scene.note_unapplied();
    scene.validate().map_err(|e| match e {
        Error::Scene { path: None, message } => l.err(message),
        e => e,
    })?;
    Ok(scene)
}

/// The file's shadows: on with `shadows = true` or a `[shadows]` table, every light casting
/// unless it says `cast_shadows = false`; without either, on for the lights that say
/// `cast_shadows = true`; off with `shadows = false`.
fn shadows(file: &SceneFile) -> Option<crate::scene::Shadows> {
    let says = |k: usize| file.light.get(k).and_then(LightFile::cast_shadows);
    let mut s = crate::scene::Shadows::default();
    let all = match &file.shadows {
        Some(ShadowsFile::On(false)) => return None,
        Some(ShadowsFile::On(true)) => true,
        Some(ShadowsFile::Table(t)) => {
            s.resolution = t.map.unwrap_or(s.resolution);
            s.kernel = t.kernel.unwrap_or(s.kernel);
            true
        }
        None => false,
    };
    s.casters = (0..MAX_LIGHTS)
        .filter(|&k| says(k).unwrap_or(all))
        .fold(0, |m, k| m | 1 << k);
    (all || s.casters != 0).then_some(s)
}

/// One scene file being read: its path, text (for line and column) and path policy.
struct Loader<'a> {
    path: &'a Path,
    text: &'a str,
    policy: &'a PathPolicy,
}

impl Loader<'_> {
    /// An error about the file.
    fn err(&self, message: String) -> Error {
        Error::Scene {
            path: Some(self.path.to_path_buf()),
            message,
        }
    }

    /// An error about a value, located at the value in the file.
    fn at(&self, span: std::ops::Range<usize>, message: String) -> Error {
        let (l, c) = line_col(self.text, span.start);
        self.err(format!("line {l}, column {c}: {message}"))
    }

    /// A `mode` key's preset, or `default` without one.
    fn mode(&self, m: Option<&Spanned<String>>, default: Preset) -> Result<Preset> {
        match m {
            Some(m) => crate::shading::parse_name::<Preset>("mode", m.get_ref()).map_err(|e| self.at(m.span(), e)),
            None => Ok(default),
        }
    }

    /// The `[output]` table: size, background, sRGB, samples, sample shading, budget.
    fn output(&self, out: &OutputFile, scene: &mut Scene) -> Result<()> {
        if let Some(size) = &out.size {
            let [w, h] = *size.get_ref();
            if w == 0 || h == 0 {
                return Err(self.at(
                    size.span(),
                    format!("output size {w}x{h}: width and height must be at least 1"),
                ));
            }
            scene.size = (w, h);
        }
        if let Some(b) = out.background {
            scene.background = b;
        }
        if out.srgb.unwrap_or(false) {
            scene.output = OutputFormat::Srgb;
        }
        scene.samples = out.samples.unwrap_or(1);
        scene.sample_shading = out.sample_shading.unwrap_or(false);
        if scene.sample_shading && scene.samples <= 1 && out.max_error.is_none() {
            scene
                .warnings
                .push("sample_shading does nothing at 1 sample per pixel: set samples = 4, say".into());
        }
        if let Some(e) = &out.max_error {
            let v = *e.get_ref();
            if !(v.is_finite() && v > 0.0) {
                return Err(self.at(e.span(), format!("max_error = {v}: a positive RMSE, e.g. 0.006")));
            }
            scene.max_error = Some(v);
        }
        Ok(())
    }

    /// The `[[light]]` tables, at most `MAX_LIGHTS`, directions normalised.
    fn lights(&self, lights: &[LightFile]) -> Result<Vec<Light>> {
        if lights.len() > MAX_LIGHTS {
            return Err(self.err(format!(
                "{} lights given; at most {} are supported",
                lights.len(),
                MAX_LIGHTS
            )));
        }
        let unit = |k: usize, d: &[f64; 3]| {
            v3(*d)
                .try_normalize()
                .ok_or_else(|| self.err(format!("light {}: direction {d:?} has no length", k + 1)))
        };
        lights
            .iter()
            .enumerate()
            .map(|(k, one)| match one {
                LightFile::Directional { direction, color, .. } => Ok(Light::Directional {
                    direction: unit(k, direction)?,
                    color: color.unwrap_or([0.8; 3]),
                }),
                LightFile::Point {
                    position,
                    color,
                    falloff,
                    range,
                    ..
                } => Ok(Light::Point {
                    position: v3(*position),
                    color: color.unwrap_or([0.8; 3]),
                    falloff: self.falloff(k, *falloff, *range)?,
                }),
                LightFile::Spot {
                    position,
                    direction,
                    inner_cone,
                    outer_cone,
                    color,
                    falloff,
                    range,
                    ..
                } => Ok(Light::Spot {
                    position: v3(*position),
                    direction: unit(k, direction)?,
                    inner_deg: inner_cone.unwrap_or(0.0),
                    outer_deg: outer_cone.unwrap_or(45.0),
                    color: color.unwrap_or([0.8; 3]),
                    falloff: self.falloff(k, *falloff, *range)?,
                }),
            })
            .collect()
    }

    /// Light `k`'s `falloff` (default none, as the lecture's lights) and its `range`.
    fn falloff(&self, k: usize, falloff: Option<FalloffFile>, range: Option<f64>) -> Result<Falloff> {
        match (falloff.unwrap_or(FalloffFile::None), range) {
            (FalloffFile::None, None) => Ok(Falloff::None),
            (FalloffFile::None, Some(_)) => {
                Err(self.err(format!("light {}: range needs falloff = \"inverse-square\"", k + 1)))
            }
            (FalloffFile::InverseSquare, range) => Ok(Falloff::InverseSquare { range }),
        }
    }

    /// What object `which`'s `mesh` (and `stacks`) names.
    fn source(&self, o: &ObjectFile, which: &str) -> Result<MeshSource> {
        let stacks = o.stacks.as_ref().map(|s| *s.get_ref());
        let source = match o.mesh.get_ref().as_str() {
            "sphere" => MeshSource::Sphere {
                stacks: stacks.unwrap_or(64),
            },
            "torus" => MeshSource::Torus {
                segments: stacks.unwrap_or(32),
            },
            "cube" => MeshSource::Cube,
            "plane" => MeshSource::Plane,
            p if p.to_ascii_lowercase().ends_with(".obj") => MeshSource::File(
                self.policy
                    .resolve(self.path, p)
                    .map_err(|e| self.at(o.mesh.span(), e.to_string()))?,
            ),
            other => {
                return Err(self.at(
                    o.mesh.span(),
                    format!(
                        "{which}: mesh {other:?} is neither sphere, torus, cube, plane nor an .obj, .gltf or .glb path"
                    ),
                ))
            }
        };
        if let (Some(s), false) = (
            &o.stacks,
            matches!(source, MeshSource::Sphere { .. } | MeshSource::Torus { .. }),
        ) {
            return Err(self.at(
                s.span(),
                format!("{which}: `stacks` applies only to mesh = \"sphere\" or \"torus\""),
            ));
        }
        Ok(source)
    }

    /// Object `k`: its mesh (shared through `meshes` with every object naming the same one),
    /// material (the OBJ's MTL, then the file's keys), mode, silhouettes and transform.
    fn object(
        &self,
        k: usize,
        o: &ObjectFile,
        scene_mode: Preset,
        meshes: &mut Vec<(MeshSource, Arc<mesh::Mesh>, Option<mesh::ObjMaterial>)>,
        warnings: &mut Vec<String>,
    ) -> Result<Object> {
        let which = format!("object {}", k + 1);
        let source = self.source(o, &which)?;
        let mut material = Material::default();
        let mesh = match meshes.iter().find(|(src, _, _)| *src == source) {
            Some((_, m, mtl)) => {
                if let (Some(mtl), MeshSource::File(p)) = (mtl, &source) {
                    apply_mtl(&mut material, mtl, p, self.policy, warnings)?;
                }
                m.clone()
            }
            None => {
                let (m, mtl) = match &source {
                    MeshSource::File(p) => {
                        let loaded = mesh::load_obj(p, &mesh::ObjOptions::within(self.policy))
                            .map_err(|e| self.at(o.mesh.span(), format!("{which}: {e}")))?;
                        warnings.extend(loaded.warnings);
                        if let Some(mtl) = &loaded.material {
                            apply_mtl(&mut material, mtl, p, self.policy, warnings)?;
                        }
                        (loaded.mesh, loaded.material)
                    }
                    s => {
                        let span = o.stacks.as_ref().map_or_else(|| o.mesh.span(), |s| s.span());
                        (build_mesh(s).map_err(|e| self.at(span, format!("{which}: {e}")))?, None)
                    }
                };
                let m = Arc::new(m);
                meshes.push((source.clone(), m.clone(), mtl));
                m
            }
        };
        if let Some(m) = &o.material {
            self.material(m, &mut material)?;
        }
        let preset = self.mode(o.mode.as_ref(), scene_mode)?;
        Ok(Object {
            source,
            mesh,
            transform: transform_of(o),
            material,
            shading: preset.shading(),
            silhouettes: silhouettes_of(o, preset),
            spin: v3(o.spin.unwrap_or([0.0; 3])),
            double_sided: o.double_sided,
            skin: None,
            morph: None,
        })
    }

    /// Object `k`, whose `mesh` is a glTF file: every primitive instance of its default scene,
    /// the object's transform over each one's, drawn as its material chooses unless the
    /// object or the scene asks for a `mode`; `[object.material]` keys override its material.
    fn gltf_objects(
        &self,
        k: usize,
        o: &ObjectFile,
        scene_mode: Option<Preset>,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<Object>> {
        let which = format!("object {}", k + 1);
        let path = self
            .policy
            .resolve(self.path, o.mesh.get_ref())
            .map_err(|e| self.at(o.mesh.span(), e.to_string()))?;
        let loaded =
            super::gltf::load(&path, self.policy).map_err(|e| self.at(o.mesh.span(), format!("{which}: {e}")))?;
        warnings.extend(loaded.warnings);
        let asked = match &o.mode {
            Some(m) => Some(self.mode(Some(m), Preset::Flat)?),
            None => scene_mode,
        };
        let outer = transform_of(o);
        let mut objects = Vec::with_capacity(loaded.objects.len());
        for mut g in loaded.objects {
            if let Some(m) = &o.material {
                self.material(m, &mut g.material)?;
            }
            if let Some(p) = asked {
                g.shading = p.shading();
            }
            g.transform = outer * g.transform;
            g.silhouettes = silhouettes_of(o, asked.unwrap_or(Preset::Flat));
            g.spin = v3(o.spin.unwrap_or([0.0; 3]));
            g.double_sided = o.double_sided.or(g.double_sided);
            // A scene file draws no animation: morph weights meant to move are applied now.
            if g.morphed() {
                g.mesh = Arc::new(g.mesh.posed(g.morph, None));
                g.morph = None;
            }
            objects.push(g);
        }
        Ok(objects)
    }

    /// An object's `[object.material]` keys over what it had (defaults, or its MTL's).
    fn material(&self, m: &MaterialFile, material: &mut Material) -> Result<()> {
        material.color = m.color.unwrap_or(material.color);
        material.specular = m.specular.unwrap_or(material.specular);
        material.shininess = m.shininess.unwrap_or(material.shininess);
        material.emissive = m.emissive.unwrap_or(material.emissive);
        if let Some(t) = &m.texture {
            // Named by the user: unreadable is an error, not a fallback.
            material.texture = Some(Arc::new(Texture::load(&self.policy.resolve(self.path, t)?)?));
        }
        if let Some(g) = &m.gooch {
            let d = Gooch::default();
            material.gooch = Gooch {
                b: g.b.unwrap_or(d.b),
                y: g.y.unwrap_or(d.y),
                alpha: g.alpha.unwrap_or(d.alpha),
                beta: g.beta.unwrap_or(d.beta),
            };
        }
        Ok(())
    }
}

/// Whether a `mesh` value names a glTF file.
fn is_gltf(mesh: &str) -> bool {
    let m = mesh.to_ascii_lowercase();
    m.ends_with(".gltf") || m.ends_with(".glb")
}

/// An object's `translate`, `rotate` (degrees, applied Z, Y, X) and `scale`.
fn transform_of(o: &ObjectFile) -> DMat4 {
    let r = o.rotate.unwrap_or([0.0; 3]).map(f64::to_radians);
    DMat4::from_scale_rotation_translation(
        v3(o.scale.unwrap_or([1.0; 3])),
        DQuat::from_euler(EulerRot::ZYX, r[2], r[1], r[0]),
        v3(o.translate.unwrap_or([0.0; 3])),
    )
}

/// An object's silhouettes: its `silhouettes` key, else its mode's default.
fn silhouettes_of(o: &ObjectFile, preset: Preset) -> Option<Silhouettes> {
    match &o.silhouettes {
        None => preset.silhouettes().then(Silhouettes::default),
        Some(SilhouettesFile::On(on)) => on.then(Silhouettes::default),
        Some(SilhouettesFile::Styled(st)) => {
            let d = Silhouettes::default();
            Some(Silhouettes {
                width: st.width.unwrap_or(d.width),
                color: st.color.unwrap_or(d.color),
            })
        }
    }
}
