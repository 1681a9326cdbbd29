//! Scenes: camera, light, objects with materials and shading, output settings.
//!
//! A [`Scene`] is fully resolved — meshes loaded, numbers validated — so the renderer can
//! trust it. It comes from a scene file ([`Scene::load`]), from a bare OBJ with a framing
//! camera ([`Scene::from_obj`]), or is the built-in canonical scene ([`Scene::lecture_sphere`]).

pub mod animation;
mod camera;
mod overrides;
pub mod shadows;
mod texture;

pub use camera::Camera;

pub use overrides::{parse_rgb, parse_size, parse_tessellation, Overrides, Tessellation};
pub use shadows::Shadows;
pub use texture::{Sampling, Texture, Wrap};

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DMat3, DMat4, DVec3};

use crate::mesh::{self, Mesh};
use crate::paths::PathPolicy;
use crate::shading::{Preset, Shading, Silhouettes};
use crate::{Error, Result};

/// The most lights a scene may have (the size of the light arrays in the shaders' uniform
/// block; the count itself is a specialization constant).
pub const MAX_LIGHTS: usize = 8;

/// What the colour attachment stores.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum OutputFormat {
    /// 8-bit UNORM: a pixel holds round(255 clamp(c, 0, 1)), the lecture's c itself.
    #[default]
    Unorm,
    /// 8-bit sRGB: c encoded for display.
    Srgb,
    /// 32-bit float with the final clamp off, so the raw shaded values (any NaN or Inf
    /// among them) can be read back in [`crate::Frame::float`] (the tests use it).
    Float,
}

/// A light source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// A distant light: `direction` points *toward* the light (unit length).
    Directional {
        /// Unit vector toward the light.
        direction: DVec3,
        /// c_l.
        color: [f32; 3],
    },
    /// A point light at `position`.
    Point {
        /// World position.
        position: DVec3,
        /// c_l.
        color: [f32; 3],
        /// How c_l falls off with distance (the lecture's lights: not at all).
        falloff: Falloff,
    },
    /// A spot light at `position` shining along `direction`: full c_l within `inner_deg` of
    /// its axis, none beyond `outer_deg`, and between them KHR_lights_punctual's blend,
    /// s = clamp((cos θ − cos outer) / (cos inner − cos outer), 0, 1)².
    Spot {
        /// World position.
        position: DVec3,
        /// Unit vector along which the light shines.
        direction: DVec3,
        /// Half-angle of the full-intensity cone, degrees, in [0, outer_deg).
        inner_deg: f64,
        /// Half-angle of the lit cone, degrees, in (inner_deg, 90].
        outer_deg: f64,
        /// c_l.
        color: [f32; 3],
        /// How c_l falls off with distance.
        falloff: Falloff,
    },
}

/// How a point or spot light's c_l falls off with the distance d to it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Falloff {
    /// Not at all: c_l at every distance, as the lecture's lights.
    #[default]
    None,
    /// c_l / d², and with a `range`, times max(0, 1 − (d / range)⁴), zero beyond it: the
    /// falloff KHR_lights_punctual specifies.
    InverseSquare {
        /// Where the light stops (> 0); `None`: nowhere.
        range: Option<f64>,
    },
}

impl Light {
    /// c_l.
    pub fn color(&self) -> [f32; 3] {
        match *self {
            Light::Directional { color, .. } | Light::Point { color, .. } | Light::Spot { color, .. } => color,
        }
    }

    /// A point or spot light's position.
    pub fn position(&self) -> Option<DVec3> {
        match *self {
            Light::Directional { .. } => None,
            Light::Point { position, .. } | Light::Spot { position, .. } => Some(position),
        }
    }

    /// The unit vector toward the light from world point `p`.
    pub fn toward(&self, p: DVec3) -> DVec3 {
        match *self {
            Light::Directional { direction, .. } => direction,
            Light::Point { position, .. } | Light::Spot { position, .. } => (position - p).normalize_or_zero(),
        }
    }

    /// The factor c_l is multiplied by at world point `p`: the distance falloff times the spot
    /// cone. 1 for the lecture's lights.
    pub fn attenuation(&self, p: DVec3) -> f64 {
        let (falloff, cone) = match *self {
            Light::Directional { .. } => return 1.0,
            Light::Point { falloff, .. } => (falloff, 1.0),
            Light::Spot {
                position,
                direction,
                inner_deg,
                outer_deg,
                ..
            } => {
                let (inner, outer) = (inner_deg.to_radians().cos(), outer_deg.to_radians().cos());
                let cd = direction.dot((p - position).normalize_or_zero());
                (
                    self.falloff(),
                    ((cd - outer) / (inner - outer).max(1e-3)).clamp(0.0, 1.0).powi(2),
                )
            }
        };
        let d2 = self.position().map_or(1.0, |q| (q - p).length_squared());
        cone * match falloff {
            Falloff::None => 1.0,
            Falloff::InverseSquare { range } => {
                let window = range.map_or(1.0, |r| (1.0 - (d2 / (r * r)).powi(2)).clamp(0.0, 1.0));
                window / d2.max(FALLOFF_MIN_D2)
            }
        }
    }

    /// Checks every number the shaders will see: finite, unit directions, valid cones.
    pub fn validate(&self) -> Result<()> {
        let c = self.color();
        if !c.iter().all(|x| x.is_finite() && *x >= 0.0) {
            return Err(Error::limit(
                "light color",
                format!("{c:?}"),
                "finite, non-negative components",
            ));
        }
        let unit = |what: &str, d: DVec3| {
            if d.is_finite() && (d.length() - 1.0).abs() <= 1e-9 {
                Ok(())
            } else {
                Err(Error::limit(what, format!("{d:?}"), "a non-zero, finite vector"))
            }
        };
        if let Some(position) = self.position() {
            if !position.is_finite() {
                return Err(Error::limit("light position", format!("{position:?}"), "finite"));
            }
        }
        if let Falloff::InverseSquare { range: Some(r) } = self.falloff() {
            if !(r > 0.0 && r.is_finite()) {
                return Err(Error::limit("light range", r, "a finite distance > 0"));
            }
        }
        match *self {
            Light::Directional { direction, .. } => unit("light direction", direction)?,
            Light::Point { .. } => {}
            Light::Spot {
                direction,
                inner_deg,
                outer_deg,
                ..
            } => {
                unit("spot direction", direction)?;
                if !(outer_deg > 0.0 && outer_deg <= 90.0) {
                    return Err(Error::limit("spot outer cone", outer_deg, "degrees in (0, 90]"));
                }
                if !(inner_deg >= 0.0 && inner_deg < outer_deg) {
                    return Err(Error::limit(
                        "spot inner cone",
                        inner_deg,
                        format!("degrees in [0, outer cone = {outer_deg})"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The light's falloff (none for a distant light).
    pub fn falloff(&self) -> Falloff {
        match *self {
            Light::Directional { .. } => Falloff::None,
            Light::Point { falloff, .. } | Light::Spot { falloff, .. } => falloff,
        }
    }
}

/// d² is kept above this in the inverse-square falloff, so a surface at the light itself is
/// lit brightly rather than infinitely (the shaders use the same bound).
pub const FALLOFF_MIN_D2: f64 = 1e-8;

/// Gooch cool-to-warm parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gooch {
    /// Blue of the cool colour.
    pub b: f32,
    /// Yellow of the warm colour.
    pub y: f32,
    /// Share of c_r in the cool colour.
    pub alpha: f32,
    /// Share of c_r in the warm colour.
    pub beta: f32,
}

impl Default for Gooch {
    fn default() -> Gooch {
        Gooch {
            b: 0.4,
            y: 0.4,
            alpha: 0.2,
            beta: 0.6,
        }
    }
}

/// Surface properties.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// c_r, the diffuse reflectance.
    pub color: [f32; 3],
    /// Multiplies c_l in the highlight (the lecture uses 1).
    pub specular: [f32; 3],
    /// The Phong exponent p.
    pub shininess: f32,
    /// Gooch parameters.
    pub gooch: Gooch,
    /// The texture of textured shading (`map_Kd` or the scene's); `None` until needed.
    pub texture: Option<Arc<Texture>>,
    /// Textured shading discards the fragments whose texture alpha (bilinear, linear) is
    /// below this, in [0, 1] (glTF's `alphaMode` MASK); `None`: every fragment is kept.
    pub alpha_cutoff: Option<f32>,
    /// The share of `specular` a vertex colour scales, per channel: a glTF metal's highlight
    /// is its base colour, which COLOR_0 multiplies, so with tint t the highlight colour is
    /// specular + metal_tint · (t − 1). 0 for every material but a glTF metallic one.
    pub metal_tint: [f32; 3],
    /// Light the surface gives off itself, added to its shaded (and textured) colour before
    /// the clamp: glTF's `emissiveFactor` × `KHR_materials_emissive_strength`. 0 by default.
    pub emissive: [f32; 3],
    /// A tangent-space normal map (glTF's `normalTexture`), applied where the object is lit
    /// per pixel (see [`Object::normal_mapped`]).
    pub normal_map: Option<NormalMap>,
    /// glTF's metallic-roughness, occlusion and emissive textures, read per pixel (see
    /// [`Object::material_mapped`]).
    pub maps: Option<MaterialMaps>,
    /// glTF's `alphaMode` BLEND: drawn after the opaque surfaces, objects back to front
    /// ([`Scene::blend_order`]), over what lies behind with this alpha (times the texture's,
    /// where textured), without writing depth. `None`: opaque.
    pub blend: Option<f32>,
}

/// glTF's per-pixel material inputs on the lecture's models. Per pixel, with base = `base` ×
/// the base colour texture (× a vertex colour), metallic = `metallic` × B and roughness =
/// `roughness` × G of `metal_roughness`: c_r = base (1 − metallic), the highlight colour
/// F0 = mix(0.04, base, metallic) and p = 2/α² − 2, α = roughness² (as the factors map, see
/// docs/gltf.md); c_a is scaled by `occlusion`'s R and `emissive` multiplies the material's
/// emissive colour. A map the file does not give is one white texel.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialMaps {
    /// What multiplies the base colour texture: glTF's `baseColorFactor` where the texture
    /// is a white texel, 1 where the factor is in the texture.
    pub base: [f32; 3],
    /// G: roughness, B: metalness (linear).
    pub metal_roughness: Arc<Texture>,
    /// glTF's `metallicFactor`.
    pub metallic: f32,
    /// glTF's `roughnessFactor`.
    pub roughness: f32,
    /// R: the ambient term's factor, 1 + strength (ao − 1) with `occlusionTexture.strength`
    /// applied on load (linear).
    pub occlusion: Arc<Texture>,
    /// The emissive colour's texture (sRGB).
    pub emissive: Arc<Texture>,
    /// The material they belong to, as messages name it.
    pub material: String,
}

/// A tangent-space normal map: the texel's RGB in [0, 1] is (2 rgb − 1), x along the tangent,
/// y along the bitangent, z along the normal; x and y scaled by `scale`, then normalised.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalMap {
    /// The map, linear (never sRGB), read through its own sampler.
    pub texture: Arc<Texture>,
    /// glTF's `normalTexture.scale`.
    pub scale: f32,
    /// The material it belongs to, as messages name it.
    pub material: String,
}

impl Default for Material {
    fn default() -> Material {
        Material {
            color: [0.8, 0.3, 0.2],
            specular: [1.0; 3],
            shininess: 32.0,
            gooch: Gooch::default(),
            texture: None,
            alpha_cutoff: None,
            metal_tint: [0.0; 3],
            emissive: [0.0; 3],
            normal_map: None,
            maps: None,
            blend: None,
        }
    }
}

/// Where an object's mesh comes from (kept so a tessellation can be changed later).
#[derive(Clone, Debug, PartialEq)]
pub enum MeshSource {
    /// Unit UV sphere with this many stacks.
    Sphere {
        /// Rings of latitude.
        stacks: u32,
    },
    /// Torus around Y (radii 1 and 0.4) with this many segments around the tube.
    Torus {
        /// Steps around the tube (twice as many around the axis).
        segments: u32,
    },
    /// Cube of side 2.
    Cube,
    /// 2×2 square in the XZ plane.
    Plane,
    /// A mesh file: an OBJ, or a glTF (one object per primitive instance).
    File(PathBuf),
}

/// One thing to draw.
#[derive(Clone, Debug)]
pub struct Object {
    /// Where the mesh came from.
    pub source: MeshSource,
    /// The mesh (shared between objects using the same source).
    pub mesh: Arc<Mesh>,
    /// Object → world, in f64.
    pub transform: DMat4,
    /// Surface properties.
    pub material: Material,
    /// How it is shaded.
    pub shading: Shading,
    /// Silhouette edges drawn over it, if any.
    pub silhouettes: Option<Silhouettes>,
    /// Animation: degrees per frame about the object's own X, Y and Z axes (see
    /// [`Scene::at_frame`]).
    pub spin: DVec3,
    /// `Some(true)`: draw both sides of every face; `Some(false)`: cull the back faces even if
    /// the mesh is not closed; `None`: cull only where it cannot change the image (a closed
    /// mesh seen from outside).
    pub double_sided: Option<bool>,
    /// Its skin and pose, where its mesh is skinned: the joints place the vertices, and
    /// `transform` applies after them.
    pub skin: Option<animation::Skinning>,
    /// Its morph targets' weights this frame, where they change while it is drawn (its
    /// mesh then carries the targets, [`Mesh::morphs`]; weights that never change were
    /// applied to the mesh when it was read).
    pub morph: Option<[f32; mesh::MAX_MORPH_TARGETS]>,
}

impl Object {
    /// `mesh` from `source` with every other field at its default: no transform, the default
    /// material, flat shading, no silhouettes, no spin, culling decided by the mesh.
    pub fn new(mesh: Arc<Mesh>, source: MeshSource) -> Object {
        Object {
            mesh,
            source,
            transform: DMat4::IDENTITY,
            material: Material::default(),
            shading: Preset::Flat.shading(),
            silhouettes: None,
            spin: DVec3::ZERO,
            double_sided: None,
            skin: None,
            morph: None,
        }
    }

    /// Whether its skin moves its vertices: it has a skin, and its mesh the weights. (Either
    /// alone is drawn as a rigid mesh placed by `transform`.)
    pub fn skinned(&self) -> bool {
        self.skin.is_some() && self.mesh.skin.is_some()
    }

    /// Whether its morph weights move its vertices while it is drawn: it has weights, and
    /// its mesh the targets.
    pub fn morphed(&self) -> bool {
        self.morph.is_some() && self.mesh.morphs.is_some()
    }

    /// Whether its mesh moves while it is drawn: skinned or morphed.
    pub fn deformed(&self) -> bool {
        self.skinned() || self.morphed()
    }

    /// Its mesh as this frame draws it: morphed and skinned (in f64, see [`Mesh::posed`]),
    /// or the mesh itself.
    pub fn posed_mesh(&self) -> Arc<Mesh> {
        match self.deformed() {
            true => Arc::new(self.mesh.posed(self.morph, self.skin.as_ref().map(|s| &s.matrices[..]))),
            false => self.mesh.clone(),
        }
    }

    /// The bounds of its mesh this frame, before `transform` (posed, where it moves).
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.posed_mesh().bounds()
    }

    /// Whether its normal map is applied: where it has one, is lit per pixel by a model that
    /// lights (not unlit), and its mesh has the texture coordinates and tangents the map
    /// needs. Face and vertex lighting have no per-pixel normal to perturb.
    pub fn normal_mapped(&self) -> bool {
        self.material.normal_map.is_some()
            && self.shading.interpolation == crate::shading::Interpolation::Pixel
            && self.shading.model != crate::shading::Model::Unlit
            && self.mesh.texcoords.is_some()
            && self.mesh.tangents.is_some()
    }

    /// Whether its material maps are applied: where it has them, is textured and lit per
    /// pixel by a model with c_r, F0 and p (not the lecture's shader, which has none, and not
    /// unlit), and its mesh has texture coordinates.
    pub fn material_mapped(&self) -> bool {
        use crate::shading::Model;
        self.material.maps.is_some()
            && self.material.texture.is_some()
            && self.shading.textured
            && self.shading.interpolation == crate::shading::Interpolation::Pixel
            && !matches!(self.shading.model, Model::Lecture | Model::Unlit)
            && self.mesh.texcoords.is_some()
    }

    /// The inverse-transpose of the transform's upper 3×3, for normals. Errors when the
    /// transform is singular (a zero scale), where no normal transform exists.
    pub fn normal_matrix(&self) -> Result<DMat3> {
        let m = DMat3::from_mat4(self.transform);
        let det = m.determinant();
        let scale = m.x_axis.length() * m.y_axis.length() * m.z_axis.length();
        // NaN compares false, so a non-finite determinant is refused too.
        let invertible = det.is_finite() && det.abs() > 1e-12 * scale;
        if !invertible {
            return Err(Error::limit(
                "object transform determinant",
                det,
                "non-zero (no axis may be scaled to 0)",
            ));
        }
        Ok(m.inverse().transpose())
    }
}

/// Everything a frame needs.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// The lights: 1 to [`MAX_LIGHTS`], distant and point lights in any mix.
    pub lights: Vec<Light>,
    /// c_a, the ambient light.
    pub ambient: [f32; 3],
    /// What to draw.
    pub objects: Vec<Object>,
    /// Clear colour.
    pub background: [f32; 3],
    /// Output width and height in pixels.
    pub size: (u32, u32),
    /// What a pixel holds: the lecture's c (UNORM, the default), its sRGB encoding, or the
    /// raw float.
    pub output: OutputFormat,
    /// Samples per pixel (MSAA); 1 is none.
    pub samples: u32,
    /// With samples > 1, shade each sample, not each pixel: smooths textures, not only edges.
    pub sample_shading: bool,
    /// An error budget (RMSE against the exact surface) the scene asks to be rendered within
    /// (`max_error` in `[output]`); see [`crate::budget`].
    pub max_error: Option<f64>,
    /// Messages worth showing the user (a missing MTL, say).
    pub warnings: Vec<String>,
    /// The cameras a file defines, by name; `camera` is the first unless
    /// [`Scene::use_camera`] picks another.
    pub cameras: Vec<(String, Camera)>,
    /// The animations a file defines.
    pub animations: Vec<Arc<animation::Animation>>,
    /// The one [`Scene::at_frame`] plays (the first, unless [`Scene::use_animation`] picks
    /// another), at [`Scene::fps`].
    pub animation: Option<Arc<animation::Animation>>,
    /// Frames per second of a played animation (`--fps`).
    pub fps: f64,
    /// Shadow maps for the lights that cast; `None`: no shadows, and nothing is built for
    /// them.
    pub shadows: Option<Shadows>,
}

impl Default for Scene {
    /// The canonical scene without its sphere: the camera at (0, 0, 3) with a 45° field of
    /// view, one distant light from normalize(1, 1, 1) of colour 0.8, ambient 0.1, 512×512,
    /// black. Every loader starts here, so defaults are written once.
    fn default() -> Scene {
        Scene {
            camera: Camera::default(),
            lights: vec![Light::Directional {
                direction: DVec3::ONE.normalize(),
                color: [0.8; 3],
            }],
            ambient: [0.1; 3],
            objects: Vec::new(),
            background: [0.0; 3],
            size: (512, 512),
            output: OutputFormat::Unorm,
            samples: 1,
            max_error: None,
            sample_shading: false,
            warnings: Vec::new(),
            cameras: Vec::new(),
            animations: Vec::new(),
            animation: None,
            fps: 30.0,
            shadows: None,
        }
    }
}

impl Scene {
    /// Width over height of the output.
    pub fn aspect(&self) -> f64 {
        self.size.0 as f64 / self.size.1 as f64
    }

    /// Whether fragments run once per sample: [`Scene::sample_shading`] with more than one.
    pub fn shades_per_sample(&self) -> bool {
        self.sample_shading && self.samples > 1
    }

    /// The canonical scene of the lecture: a unit sphere of `stacks` stacks at the origin,
    /// seen from (0, 0, 3) with a 45° field of view, lit from normalize(1, 1, 1).
    pub fn lecture_sphere(stacks: u32) -> Result<Scene> {
        let source = MeshSource::Sphere { stacks };
        Ok(Scene {
            objects: vec![Object::new(Arc::new(build_mesh(&source)?), source)],
            ..Scene::default()
        })
    }

    /// A scene of one OBJ, framed by the camera, lit like the canonical scene. Its MTL's
    /// `Kd`, `Ks`, `Ns` and `map_Kd` set the material where present. Files it names must lie
    /// in its folder.
    pub fn from_obj(path: &Path) -> Result<Scene> {
        Scene::from_obj_in(path, &PathPolicy::confined_to_folder_of(path))
    }

    /// [`Scene::from_obj`] with the rule for paths the OBJ and MTL name (a scene file's).
    pub(crate) fn from_obj_in(path: &Path, policy: &PathPolicy) -> Result<Scene> {
        let mut scene = Scene::default();
        let mesh::LoadedObj {
            mesh,
            material: mtl,
            warnings,
        } = mesh::load_obj(path, &mesh::ObjOptions::within(policy))?;
        let (lo, hi) = mesh.bounds();
        scene.camera = Camera::framing(lo, hi, 45.0, scene.aspect());
        let mut object = Object::new(Arc::new(mesh), MeshSource::File(path.to_path_buf()));
        scene.warnings = warnings;
        if let Some(m) = mtl {
            apply_mtl(&mut object.material, &m, path, policy, &mut scene.warnings)?;
        }
        scene.objects.push(object);
        scene.validate()?;
        Ok(scene)
    }

    /// Views the scene through the file's camera named `which`, or at index `which`
    /// (`--camera`); the error lists the cameras there are.
    pub fn use_camera(&mut self, which: &str) -> Result<()> {
        self.camera = pick(&self.cameras, |(n, _)| n, which, "camera", "a camera")?.1;
        Ok(())
    }

    /// Plays the file's animation named `which`, or at index `which` (`--animation`); the
    /// error lists the animations there are.
    pub fn use_animation(&mut self, which: &str) -> Result<()> {
        self.animation = Some(pick(&self.animations, |a| &a.name, which, "animation", "an animation")?.clone());
        Ok(())
    }

    /// The scene at frame `k` of an animation: a file's animation sampled at k / fps, each
    /// object placed down its node path (a skinned one posed by its joints instead, a
    /// morphed one given its weights); then every object turned by `k` times its spin, about
    /// its own origin, before its transform.
    pub fn at_frame(&self, k: u32) -> Scene {
        let mut s = self.clone();
        if let Some(a) = &self.animation {
            let t = k as f64 / self.fps;
            let local = a.locals_at(t);
            let placed = a.transforms_of(&local);
            if placed.len() == s.objects.len() {
                for (k, (o, m)) in s.objects.iter_mut().zip(placed).enumerate() {
                    if let (Some(w), Some(now)) = (o.morph.as_mut(), a.weights_at(t, k)) {
                        *w = now;
                    }
                    let skinned = o.skinned();
                    match &mut o.skin {
                        // The joints place a skinned mesh; its node's transform is not used.
                        Some(skin) if skinned => skin.matrices = skin.skin.matrices(&local),
                        _ => o.transform = m,
                    }
                }
            }
        }
        for o in &mut s.objects {
            if o.spin != DVec3::ZERO {
                let a = (o.spin * k as f64).to_array().map(f64::to_radians);
                o.transform *= DMat4::from_euler(glam::EulerRot::ZYX, a[2], a[1], a[0]);
            }
        }
        s
    }

    /// Whether any object is animated (a spin, or a file's animation).
    pub fn is_animated(&self) -> bool {
        self.animation.is_some() || self.objects.iter().any(|o| o.spin != DVec3::ZERO)
    }

    /// Replaces the lights with `light` alone.
    pub fn set_light(&mut self, light: Light) {
        self.lights = vec![light];
    }

    /// Shades every object with `shading` (silhouettes unchanged).
    pub fn set_shading(&mut self, shading: Shading) {
        for o in &mut self.objects {
            o.shading = shading;
        }
        self.fill_missing_textures();
        self.note_unapplied();
    }

    /// The blended objects (see [`Material::blend`]) in the order they are drawn: farthest
    /// first by the view depth of their bounds' centres, ties in scene order. Per object, not
    /// per triangle: objects that interleave in depth, and a blended object's own overlapping
    /// triangles (drawn in index order), are not sorted.
    pub fn blend_order(&self) -> Vec<usize> {
        let cam = &self.camera;
        let forward = (cam.target - cam.eye).normalize_or_zero();
        let mut order: Vec<(f64, usize)> = (self.objects.iter().enumerate())
            .filter(|(_, o)| o.material.blend.is_some())
            .map(|(k, o)| {
                let (lo, hi) = o.bounds();
                let centre = o.transform.transform_point3((lo + hi) * 0.5);
                (forward.dot(centre - cam.eye), k)
            })
            .collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        order.into_iter().map(|(_, k)| k).collect()
    }

    /// Warns, once per material, where its normal map or material maps are not applied (lit
    /// per face or per vertex, untextured, the lecture's shader), and once per mesh where a
    /// skinned or morphed one is asked for silhouettes: after a mode or interpolation is chosen, the
    /// warnings of an earlier choice replaced.
    pub fn note_unapplied(&mut self) {
        use crate::shading::{Interpolation, Model};
        const NOT_APPLIED: &str = " not applied here: ";
        self.warnings.retain(|w| !w.contains(NOT_APPLIED));
        let mut lines = Vec::new();
        for o in &self.objects {
            if o.silhouettes.is_some() && o.deformed() {
                let why = "its edges are found in the rest pose, and a skinned or morphed mesh moves";
                lines.push(format!("{}: silhouettes are{NOT_APPLIED}{why}", o.mesh.name));
            }
            if self.shadows.is_some() && !shadows::casts_shadow(o) {
                let why = match o.deformed() {
                    true => "the shadow pass draws the rest pose, and a skinned or morphed mesh moves",
                    false => "a blended surface lets the light through",
                };
                lines.push(format!("{}: its shadow is{NOT_APPLIED}{why}", o.mesh.name));
            }
            let lit = crate::names::name_of(&o.shading.interpolation);
            let per_pixel = o.shading.interpolation == Interpolation::Pixel;
            if let (Some(map), false) = (&o.material.normal_map, per_pixel) {
                let why = format!("{lit} lighting has no per-pixel normal");
                lines.push(format!("{}: its normal texture is{NOT_APPLIED}{why}", map.material));
            }
            let Some(maps) = o.material.maps.as_ref().filter(|_| !o.material_mapped()) else {
                continue;
            };
            let why = match o.shading.model {
                _ if !per_pixel => format!("{lit} lighting has no per-pixel material"),
                _ if !o.shading.textured => "the mode draws no textures".to_string(),
                Model::Lecture => "the lecture's shader has no c_r, F0 or p".to_string(),
                _ => "the mode is unlit".to_string(),
            };
            let what = "metallic-roughness, occlusion and emissive textures are";
            lines.push(format!("{}: its {what}{NOT_APPLIED}{why}", maps.material));
        }
        if self.shadows.is_some() && self.shades_per_sample() && self.camera.ortho.is_none() {
            lines.push(
                "shadow maps with sample shading under a perspective camera: lavapipe interpolates each \
                 sample's position off its triangle's plane, and its shadows show acne (docs/shadows.md)"
                    .into(),
            );
        }
        for line in lines {
            if !self.warnings.contains(&line) {
                self.warnings.push(line);
            }
        }
    }

    /// Points the camera (45°, perspective) at every object's vertices in the world, as an
    /// OBJ is framed.
    pub fn frame_all(&mut self) {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for o in &self.objects {
            for p in &o.posed_mesh().positions {
                let w = o.transform.transform_point3(DVec3::from_array(p.map(f64::from)));
                (lo, hi) = (lo.min(w), hi.max(w));
            }
        }
        self.camera = Camera::framing(lo, hi, 45.0, self.aspect());
    }

    /// Shades every object with a preset, silhouettes included (on for Gooch, off otherwise).
    pub fn set_preset(&mut self, preset: Preset) {
        for o in &mut self.objects {
            o.silhouettes = preset.silhouettes().then(|| o.silhouettes.unwrap_or_default());
        }
        self.set_shading(preset.shading());
    }

    /// Draws (`Some`) or stops drawing (`None`) silhouettes on every object.
    pub fn set_silhouettes(&mut self, silhouettes: Option<Silhouettes>) {
        for o in &mut self.objects {
            o.silhouettes = silhouettes;
        }
        self.note_unapplied();
    }

    /// Gives every textured object that has texture coordinates but no texture the built-in
    /// checker, with a warning. (One without coordinates is left for `validate` to refuse.)
    pub fn fill_missing_textures(&mut self) {
        for (k, o) in self.objects.iter_mut().enumerate() {
            if o.shading.textured && o.material.texture.is_none() && o.mesh.texcoords.is_some() {
                o.material.texture = Some(Texture::checker());
                self.warnings.push(format!(
                    "object {} ({}): no texture given; using the built-in checker",
                    k + 1,
                    o.mesh.name
                ));
            }
        }
    }

    /// Re-tessellates every procedural sphere (`n` stacks) and torus (`n` segments).
    pub fn set_tessellation(&mut self, n: u32) -> Result<()> {
        let (sphere, torus) = (MeshSource::Sphere { stacks: n }, MeshSource::Torus { segments: n });
        let (mut sphere_mesh, mut torus_mesh) = (None, None);
        for o in &mut self.objects {
            let (source, slot) = match o.source {
                MeshSource::Sphere { .. } => (&sphere, &mut sphere_mesh),
                MeshSource::Torus { .. } => (&torus, &mut torus_mesh),
                _ => continue,
            };
            let mesh = match slot {
                Some(m) => Arc::clone(m),
                None => slot.insert(Arc::new(build_mesh(source)?)).clone(),
            };
            o.source = source.clone();
            o.mesh = mesh;
        }
        Ok(())
    }

    /// Whether any light is a point light (then face shading needs the face centroids).
    pub fn has_point_light(&self) -> bool {
        self.lights.iter().any(|l| l.position().is_some())
    }

    /// Total triangles over all objects.
    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(|o| o.mesh.triangle_count()).sum()
    }

    /// Checks every number the GPU will see, so no NaN or undefined case reaches it.
    pub fn validate(&self) -> Result<()> {
        self.validate_with(true)
    }

    /// [`Scene::validate`], the meshes' vertices included only with `meshes` (a scene whose
    /// meshes were prepared already needs its other numbers checked alone).
    pub(crate) fn validate_with(&self, meshes: bool) -> Result<()> {
        self.camera.validate()?;
        let (w, h) = self.size;
        if w == 0 || h == 0 {
            return Err(Error::limit("output size", format!("{w}x{h}"), "at least 1x1"));
        }
        let colour = |what: &str, c: [f32; 3]| {
            if c.iter().all(|x| x.is_finite() && *x >= 0.0) {
                Ok(())
            } else {
                Err(Error::limit(what, format!("{c:?}"), "finite, non-negative components"))
            }
        };
        colour("ambient", self.ambient)?;
        colour("background", self.background)?;
        if self.lights.is_empty() || self.lights.len() > MAX_LIGHTS {
            return Err(Error::limit(
                "number of lights",
                self.lights.len(),
                format!("1..={MAX_LIGHTS}"),
            ));
        }
        for light in &self.lights {
            light.validate()?;
        }
        if let Some(s) = &self.shadows {
            s.validate(self.lights.len())?;
        }
        if self.objects.is_empty() {
            return Err(Error::Scene {
                path: None,
                message: "nothing to render: the scene has no objects".into(),
            });
        }
        for o in &self.objects {
            if meshes {
                o.mesh.validate()?;
            }
            o.normal_matrix()?;
            if !o.spin.is_finite() {
                return Err(Error::limit(
                    "object spin",
                    format!("{:?}", o.spin),
                    "finite degrees per frame",
                ));
            }
            if !o.transform.is_finite() {
                return Err(Error::limit("object transform", format!("{:?}", o.transform), "finite"));
            }
            if o.morph.is_some_and(|w| !w.iter().all(|w| w.is_finite())) {
                let what = format!("{}: morph target weights", o.mesh.name);
                return Err(Error::limit(&what, format!("{:?}", o.morph), "finite"));
            }
            if let (Some(s), true) = (&o.skin, o.skinned()) {
                let what = format!("{}: joints of skin {:?}", o.mesh.name, s.skin.name);
                let (n, used) = (s.matrices.len(), o.mesh.joints_used());
                if n > mesh::MAX_JOINTS || used > n {
                    let rule = format!("at most {} and at least the {used} its vertices use", mesh::MAX_JOINTS);
                    return Err(Error::limit(&what, n, rule));
                }
                if !s.matrices.iter().all(DMat4::is_finite) {
                    return Err(Error::limit(&what, "a non-finite matrix", "finite matrices"));
                }
            }
            colour(&format!("{}: material color", o.mesh.name), o.material.color)?;
            colour(&format!("{}: material specular", o.mesh.name), o.material.specular)?;
            colour(&format!("{}: material emissive", o.mesh.name), o.material.emissive)?;
            if o.shading.textured {
                if o.mesh.texcoords.is_none() {
                    return Err(Error::Mesh {
                        path: o.mesh.name.clone().into(),
                        line: None,
                        message: "textured shading needs texture coordinates (vt) and this mesh has none".into(),
                    });
                }
                if o.material.texture.is_none() {
                    return Err(Error::Scene {
                        path: None,
                        message: format!("{}: textured shading without a texture", o.mesh.name),
                    });
                }
            }
            if let Some(s) = o.silhouettes {
                if !(s.width.is_finite() && s.width > 0.0 && s.width <= 64.0) {
                    return Err(Error::limit("silhouette width", s.width, "pixels in (0, 64]"));
                }
                colour("silhouette color", s.color)?;
            }
            let p = o.material.shininess;
            if !(p.is_finite() && p >= 0.0) {
                return Err(Error::limit(
                    format!("{}: material shininess (Phong exponent p, MTL Ns)", o.mesh.name),
                    p,
                    "a finite number >= 0",
                ));
            }
        }
        Ok(())
    }
}

/// The item of `items` named `which`, or at index `which`; the error (about the `what`,
/// `one` being "a camera", say) lists every item by index and name.
fn pick<'a, T>(items: &'a [T], name: impl Fn(&T) -> &str, which: &str, what: &str, one: &str) -> Result<&'a T> {
    let found = match which.parse::<usize>() {
        Ok(i) => items.get(i),
        Err(_) => items.iter().find(|t| name(t) == which),
    };
    found.ok_or_else(|| {
        let names: Vec<String> = items
            .iter()
            .enumerate()
            .map(|(i, t)| format!("{i}: {}", name(t)))
            .collect();
        let there = if names.is_empty() {
            "none".into()
        } else {
            names.join(", ")
        };
        Error::limit(what, which, format!("{one} of the file ({there})"))
    })
}

/// Builds the mesh a procedural source names. An OBJ source is loaded with its material by
/// the scene loader, never built here: asking is an internal error.
pub fn build_mesh(source: &MeshSource) -> Result<Mesh> {
    match source {
        MeshSource::Sphere { stacks } => mesh::uv_sphere(*stacks),
        MeshSource::Torus { segments } => mesh::torus(*segments),
        MeshSource::Cube => Ok(mesh::cube()),
        MeshSource::Plane => Ok(mesh::plane()),
        MeshSource::File(path) => Err(Error::Internal(format!(
            "{}: an OBJ is loaded with its material, not built",
            path.display()
        ))),
    }
}

/// Takes `Kd`, `Ks`, `Ns` and `map_Kd` from an MTL material.
pub(crate) fn apply_mtl(
    material: &mut Material,
    m: &mesh::ObjMaterial,
    obj: &Path,
    policy: &PathPolicy,
    warnings: &mut Vec<String>,
) -> Result<()> {
    if let Some(t) = &m.diffuse_texture {
        // A texture outside the allowed folder is refused outright; one that is missing or
        // unreadable falls back with a warning (the user did not name it).
        match Texture::load(&policy.resolve(obj, &t.to_string_lossy())?) {
            Ok(t) => material.texture = Some(Arc::new(t)),
            Err(e) => warnings.push(format!("material {:?}: {e}; texture ignored", m.name)),
        }
    }
    if let Some(kd) = m.diffuse {
        material.color = kd;
    }
    if let Some(ks) = m.specular {
        material.specular = ks;
    }
    if let Some(ns) = m.shininess {
        material.shininess = ns;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The GPU path and the reference both read these numbers from the scene, so only a test
    /// that states them catches a wrong default.
    #[test]
    fn defaults_are_the_lecture_and_the_issue() {
        assert_eq!(
            Gooch::default(),
            Gooch {
                b: 0.4,
                y: 0.4,
                alpha: 0.2,
                beta: 0.6
            }
        );
        let s = Scene::lecture_sphere(64).unwrap();
        assert_eq!(s.size, (512, 512));
        assert_eq!(s.ambient, [0.1; 3]);
        assert_eq!(s.background, [0.0; 3]);
        assert_eq!(s.output, OutputFormat::Unorm);
        assert_eq!(
            s.lights[0],
            Light::Directional {
                direction: DVec3::ONE.normalize(),
                color: [0.8; 3]
            }
        );
        let m = &s.objects[0].material;
        assert_eq!((m.color, m.shininess), ([0.8, 0.3, 0.2], 32.0));
        let c = s.camera;
        assert_eq!(
            (c.eye, c.target, c.up),
            (DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO, DVec3::Y)
        );
        assert_eq!((c.fov_y_deg, c.near, c.far), (45.0, 0.1, 100.0));
        assert_eq!(s.objects[0].source, MeshSource::Sphere { stacks: 64 });
    }

    #[test]
    fn the_scene_file_and_the_built_in_scene_agree() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/lecture-sphere.toml");
        let (a, b) = (Scene::load(&path).unwrap(), Scene::lecture_sphere(64).unwrap());
        assert_eq!(
            (a.camera, &a.lights, a.ambient, a.size, a.background),
            (b.camera, &b.lights, b.ambient, b.size, b.background)
        );
        assert_eq!(a.objects[0].material, b.objects[0].material);
        assert_eq!(a.objects[0].source, b.objects[0].source);
    }

    /// The reference lights with `Light::attenuation` (the shaders have their own copy): its
    /// falloff, range window and spot blend at values worked by hand.
    #[test]
    fn attenuation_is_the_extensions_falloff_window_and_cone() {
        let point = |range| Light::Point {
            position: DVec3::ZERO,
            color: [1.0; 3],
            falloff: Falloff::InverseSquare { range },
        };
        let at = |d: f64| DVec3::new(0.0, d, 0.0);
        // d = 2, range 4: (1 − (2/4)⁴) / 2² = (15/16) / 4.
        assert!((point(Some(4.0)).attenuation(at(2.0)) - 0.234375).abs() < 1e-12);
        assert!((point(None).attenuation(at(2.0)) - 0.25).abs() < 1e-12);
        assert_eq!(point(Some(4.0)).attenuation(at(5.0)), 0.0, "beyond the range");
        // A spot down −Y, cones 20° and 40°, a point 30° off its axis at distance 1:
        // s = ((cos 30° − cos 40°) / (cos 20° − cos 40°))² = (0.0999810 / 0.1736482)² = 0.331508.
        let spot = Light::Spot {
            position: DVec3::ZERO,
            direction: -DVec3::Y,
            inner_deg: 20.0,
            outer_deg: 40.0,
            color: [1.0; 3],
            falloff: Falloff::None,
        };
        let p = DVec3::new(30f64.to_radians().sin(), -30f64.to_radians().cos(), 0.0);
        assert!((spot.attenuation(p) - 0.331508).abs() < 1e-6, "{}", spot.attenuation(p));
        assert_eq!(
            spot.attenuation(DVec3::new(0.0, -1.0, 0.0)),
            1.0,
            "inside the inner cone"
        );
        assert_eq!(
            spot.attenuation(DVec3::new(1.0, -0.5, 0.0)),
            0.0,
            "outside the outer cone"
        );
        let sun = Light::Directional {
            direction: DVec3::Y,
            color: [1.0; 3],
        };
        assert_eq!(sun.attenuation(at(1e6)), 1.0, "a distant light does not fall off");
    }
}
