//! What one mode means on the GPU, in one place: the shader variant and vertex layout a
//! [`Shading`] needs ([`VertexFormat`]), the specialization constants it sets (their ids named
//! here as in `shaders/common.glsl`), its cull mode, the per-draw uniform block, the colour
//! format and the pipeline cache. `prepare`, the draw and the plan all read these rules here.

use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::{DMat4, DVec4};

use super::Cull;
use crate::scene::{Falloff, Light, Object, OutputFormat, Scene, MAX_LIGHTS};
use crate::shading::{Interpolation, Model, Shading};
use crate::vk::VertexLayout;
use crate::{Error, Result};

// The SPIR-V compiled by build.rs: `SPIRV`, (file name, source, macros, bytes) for every stage
// and variant.
include!(concat!(env!("OUT_DIR"), "/spirv.rs"));

/// The specialization constants of `shaders/common.glsl`, by `constant_id`.
pub(crate) mod spec {
    /// `MODEL`: which lighting equation ([`crate::shading::Model`]).
    pub const MODEL: u32 = 1;
    /// `RAW_OUTPUT`: a float attachment receives c unclamped.
    pub const RAW_OUTPUT: u32 = 2;
    /// `LIGHT_COUNT`: how many of the uniform block's lights are lights.
    pub const LIGHT_COUNT: u32 = 3;
    /// `NORMAL_OCT`: normals arrive octahedral-encoded.
    pub const NORMAL_OCT: u32 = 4;
    /// `ALPHA_MASK`: fragments whose texture alpha is below the cutoff are discarded.
    pub const ALPHA_MASK: u32 = 5;
    /// `ATTENUATED`: some light is a point or spot light, whose c_l falls off or is coned.
    pub const ATTENUATED: u32 = 6;
    /// `PERSPECTIVE_EYE`: the frame's camera is a perspective one (the eye at the origin).
    pub const PERSPECTIVE_EYE: u32 = 7;
    /// `BLEND`: the colour leaves premultiplied by the material's (and texture's) alpha.
    pub const BLEND: u32 = 8;
    /// `SHADOW_TAPS`: PCF taps along a side of the shadow filter (with `SHADOWS`).
    pub const SHADOW_TAPS: u32 = 9;
}

/// What a render pass (and so a pipeline and a target) is made for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct PassKey {
    /// The colour attachment's format.
    pub format: vk::Format,
    /// Samples per pixel.
    pub samples: vk::SampleCountFlags,
    /// Whether the host reads the colour attachment in place (see [`Readback`]).
    pub host_read: bool,
    /// The output passes drawn beside the colour.
    pub outputs: Outputs,
}

/// The output passes beyond colour and depth a frame draws, each an extra colour attachment
/// of the same render pass (fragment outputs 1 to 3), created only when asked for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub(crate) struct Outputs {
    /// The shading normal in world space (`NORMAL_FORMAT`).
    pub normal: bool,
    /// The object's index in the scene (`ID_FORMAT`).
    pub id: bool,
    /// A multisampled frame's depth, as the bits of a sample's depth (`ID_FORMAT`, resolved
    /// like an id: one sample's value), where the depth attachment cannot be read back.
    pub depth: bool,
}

/// The normal pass's format: xyz and an unused w, 32-bit float.
pub(crate) const NORMAL_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
/// The id pass's format.
pub(crate) const ID_FORMAT: vk::Format = vk::Format::R32_UINT;

impl Outputs {
    /// Whether any is drawn.
    pub fn any(self) -> bool {
        self.normal || self.id || self.depth
    }

    /// The formats of fragment outputs 1, 2 and 3 (`None`: unused), or none at all.
    pub fn formats(self) -> Vec<Option<vk::Format>> {
        match self.any() {
            true => vec![
                self.normal.then_some(NORMAL_FORMAT),
                self.id.then_some(ID_FORMAT),
                self.depth.then_some(ID_FORMAT),
            ],
            false => Vec::new(),
        }
    }
}

/// The SPIR-V build.rs compiled as `name`.
pub(super) fn spirv(name: &str) -> Option<&'static [u8]> {
    SPIRV.iter().find(|(n, ..)| *n == name).map(|(.., b)| *b)
}

/// The name of `source` (`mesh.frag`) compiled with exactly `macros`, from build.rs's table.
fn compiled(source: &str, macros: &[&str]) -> Result<&'static str> {
    SPIRV
        .iter()
        .find(|(_, s, m, _)| *s == source && m.len() == macros.len() && macros.iter().all(|x| m.contains(x)))
        .map(|(n, ..)| *n)
        .ok_or_else(|| Error::Internal(format!("build.rs compiled no {source} with {macros:?}")))
}

named! {
    /// How vertex normals are stored: a measured trade of bytes per vertex against accuracy
    /// (`ashade-lab ab` times both and measures their error against the exact sphere).
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
    pub enum NormalFormat {
        /// Three 32-bit floats (12 bytes).
        F32 = "f32",
        /// Octahedral encoding in two 16-bit SNORM components (4 bytes); the decoded direction is
        /// within 7e-5 rad of the original (6.4e-5 is the worst seen over random directions).
        Oct16 = "oct16",
    }
}

// `named!` takes doc comments alone on its variants, so no `#[default]` there.
#[allow(clippy::derivable_impls)]
impl Default for NormalFormat {
    fn default() -> NormalFormat {
        NormalFormat::F32
    }
}

/// The layout of the silhouette edge lines: position, edge midpoint, two face normals.
pub(crate) fn edge_layout() -> VertexLayout {
    let f3 = vk::Format::R32G32B32_SFLOAT;
    VertexLayout {
        stride: 48,
        attributes: vec![(0, f3, 0), (1, f3, 12), (2, f3, 24), (3, f3, 36)],
    }
}

/// What a pipeline draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum PipelineKind {
    /// A shaded mesh.
    Mesh(MeshPipeline),
    /// Silhouette edges.
    Edges,
    /// The shadow pass's depth of the casters whose vertices are `stride` bytes apart, with
    /// the casters' depth bias ([`crate::scene::Shadows::SLOPE_BIAS`]).
    Shadow {
        /// Bytes per vertex.
        stride: u32,
    },
}

/// What a mesh pipeline is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct MeshPipeline {
    pub(crate) shading: Shading,
    /// Lights (a specialization constant).
    pub(crate) lights: u32,
    /// Faces culled.
    pub(crate) cull: Cull,
    /// What each vertex carries (attributes, shader variant).
    pub(crate) format: VertexFormat,
    /// Shaded once per sample ([`crate::Scene::sample_shading`]).
    pub(crate) per_sample: bool,
    /// Discards below the material's alpha cutoff (a specialization constant, so no other
    /// pipeline carries a `discard`, which would cost it early depth testing).
    pub(crate) alpha_mask: bool,
    /// Some light is a point or spot light (a specialization constant: under distant lights
    /// alone no fragment evaluates a falloff or a cone).
    pub(crate) attenuated: bool,
    /// The frame's camera is orthographic (each frame's, as its cull mode: a specialization
    /// constant, so a perspective frame computes the eye direction as -pos alone).
    pub(crate) orthographic: bool,
    /// glTF's material maps are read per pixel (`MATERIAL_MAPS`, see
    /// [`crate::scene::Object::material_mapped`]).
    pub(crate) maps: bool,
    /// Blended over what lies behind, premultiplied, without writing depth (a
    /// specialization constant, `BLEND`, and the pipeline's blend state).
    pub(crate) blend: bool,
    /// Under shadow maps: PCF taps along a side (`SHADOWS`, binding the frame's shadow set;
    /// `SHADOW_TAPS`); 0 without.
    pub(crate) shadow_taps: u32,
}

impl PipelineKind {
    /// Which of the renderer's 64 pipeline layouts it uses: bit 0, the base colour texture
    /// (binding 1); bit 1, the normal map (binding 2); bit 2, the material maps (bindings 3
    /// to 5); bit 3, the joint matrices (binding 6); bit 4, the morph weights (binding 7);
    /// bit 5, the frame's shadow set (set 1). Its set 0 is layout `layout() & OBJECT_SET`'s.
    /// (The shadow pass's pipelines have a layout of their own: push constants alone.)
    pub(crate) fn layout(self) -> usize {
        match self {
            PipelineKind::Mesh(m) => {
                m.shading.textured as usize
                    | (m.format.tangents as usize) << 1
                    | (m.maps as usize) << 2
                    | (m.format.skinned as usize) << 3
                    | (m.format.morphed as usize) << 4
                    | ((m.shadow_taps > 0) as usize) << 5
            }
            PipelineKind::Edges | PipelineKind::Shadow { .. } => 0,
        }
    }
}

/// What one vertex of a mesh's buffer carries: the one rule that decides a mesh pipeline's
/// vertex attributes, its shader variant and the packing of its vertex buffer (the plan
/// reports it too). Meshes share a buffer when their formats are equal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct VertexFormat {
    /// Face shading: each face's provoking vertex carries its face normal (`FACE_DATA`).
    pub face: bool,
    /// Face shading whose colour depends on the lit point — a point light, or a model with
    /// a highlight (the eye direction): the provoking vertex carries the face centroid too
    /// (`FACE_POINT`). Lambert under distant lights needs only the normal.
    pub face_point: bool,
    /// Texture coordinates (`TEXCOORDS`).
    pub textured: bool,
    /// A colour per vertex multiplying c_r (`VERTEX_ALBEDO`; the lecture's shader, which
    /// has no c_r, multiplies its colour by it as by its texture).
    pub colors: bool,
    /// A tangent per vertex and texture coordinates, for a normal map (`NORMAL_MAP`, lit per
    /// pixel only; see [`crate::scene::Object::normal_mapped`]).
    pub tangents: bool,
    /// Four joints and their weights per vertex, moved by the joint matrices in the vertex
    /// stage (`SKIN`; see [`crate::scene::Object::skinned`]).
    pub skinned: bool,
    /// Four morph targets' position and normal displacements per vertex, weighted by the
    /// frame's morph weights in the vertex stage (`MORPH`; see
    /// [`crate::scene::Object::morphed`]).
    pub morphed: bool,
    /// How the normal is stored.
    pub normals: NormalFormat,
}

impl VertexFormat {
    /// The format `shading` needs under a scene with (`point_lights`) or without point
    /// lights, for a mesh with or without vertex `colors`, without a normal map.
    pub fn new(shading: Shading, point_lights: bool, colors: bool, normals: NormalFormat) -> VertexFormat {
        let face = shading.interpolation == Interpolation::Face;
        VertexFormat {
            face,
            face_point: VertexFormat::face_point(shading, point_lights),
            textured: shading.textured,
            colors,
            tangents: false,
            skinned: false,
            morphed: false,
            normals,
        }
    }

    /// Whether each vertex carries texture coordinates: for a texture or a normal map.
    pub fn texcoords(self) -> bool {
        self.textured || self.tangents
    }

    /// Whether face shading `shading` needs the face point under a scene with or without point
    /// lights (see the field): never for other interpolations.
    pub fn face_point(shading: Shading, point_lights: bool) -> bool {
        shading.interpolation == Interpolation::Face && (point_lights || shading.model != Model::Lambert)
    }

    /// The interleaved layout: position and normal always, then the face centroid, the
    /// texture coordinates, the colour, the tangent, the joints with their weights and the
    /// morph targets' displacements where the format has them — nothing else.
    pub fn layout(self) -> VertexLayout {
        let f3 = vk::Format::R32G32B32_SFLOAT;
        let (format, bytes) = match self.normals {
            NormalFormat::F32 => (f3, 12),
            NormalFormat::Oct16 => (vk::Format::R16G16_SNORM, 4),
        };
        let mut attributes = vec![(0, f3, 0), (1, format, 12)];
        let mut stride = 12 + bytes;
        if self.face_point {
            attributes.push((2, f3, stride));
            stride += 12;
        }
        if self.texcoords() {
            attributes.push((3, vk::Format::R32G32_SFLOAT, stride));
            stride += 8;
        }
        if self.colors {
            attributes.push((4, f3, stride));
            stride += 12;
        }
        if self.tangents {
            attributes.push((5, vk::Format::R32G32B32A32_SFLOAT, stride));
            stride += 16;
        }
        if self.skinned {
            attributes.push((6, vk::Format::R16G16B16A16_UINT, stride));
            attributes.push((7, vk::Format::R32G32B32A32_SFLOAT, stride + 8));
            stride += 24;
        }
        if self.morphed {
            for k in 0..8 {
                attributes.push((8 + k, f3, stride));
                stride += 12;
            }
        }
        VertexLayout { stride, attributes }
    }

    /// The attributes' names, as `--explain` lists them.
    pub fn attribute_names(self) -> Vec<&'static str> {
        let mut a = vec!["position", if self.face { "face normal" } else { "normal" }];
        if self.face_point {
            a.push("face centroid");
        }
        if self.texcoords() {
            a.push("texcoord");
        }
        if self.colors {
            a.push(if self.face { "face colour" } else { "colour" });
        }
        if self.tangents {
            a.push("tangent");
        }
        if self.skinned {
            a.extend(["joints", "weights"]);
        }
        if self.morphed {
            a.extend(["4 target displacements", "4 target normal displacements"]);
        }
        a
    }

    /// The SPIR-V of the vertex and fragment stages for lighting evaluated per
    /// `interpolation` (face shading always has the face format), shaded per sample or not,
    /// with the output passes or not: the macros this format means, looked up in build.rs's
    /// table of what it compiled (each variant passes only the varyings its fragments read).
    pub fn shaders(
        self,
        interpolation: Interpolation,
        per_sample: bool,
        passes: bool,
        maps: bool,
        shadows: bool,
    ) -> Result<(&'static str, &'static str)> {
        let (mut vert, mut frag) = (Vec::new(), Vec::new());
        match interpolation {
            Interpolation::Pixel => {}
            Interpolation::Vertex => {
                vert.push("VERTEX_COLOR");
                frag.push("VERTEX_COLOR");
            }
            // Face shading's colour is a `flat` input, taken from the provoking vertex; the
            // centroid never reaches the fragment stage.
            Interpolation::Face => {
                vert.push("FACE_DATA");
                frag.push("FACE_DATA");
                if self.face_point {
                    vert.push("FACE_POINT");
                }
            }
        }
        for (on, m) in [
            (self.textured, "TEXCOORDS"),
            (self.colors, "VERTEX_ALBEDO"),
            (self.tangents, "NORMAL_MAP"),
            (passes, "OUTPUT_PASSES"),
            (shadows, "SHADOWS"),
        ] {
            if on {
                vert.push(m);
                frag.push(m);
            }
        }
        // Skinning changes the vertices alone.
        if self.skinned {
            vert.push("SKIN");
        }
        if self.morphed {
            vert.push("MORPH");
        }
        // The material maps change the fragments alone.
        if maps {
            frag.push("MATERIAL_MAPS");
        }
        // Shaded per sample, the inputs are read at each sample (a flat colour has none to).
        if per_sample && (interpolation != Interpolation::Face || self.textured) {
            frag.push("PER_SAMPLE");
        }
        Ok((compiled("mesh.vert", &vert)?, compiled("mesh.frag", &frag)?))
    }
}

/// A pipeline's vertex and fragment SPIR-V (none: a depth-only pipeline), vertex layout, specialization constants and cull
/// mode.
type Program = (&'static str, &'static str, VertexLayout, Vec<(u32, i32)>, Cull);

impl PipelineKind {
    /// The shaders, vertex layout, specialization constants and cull mode of this pipeline in
    /// the pass `pass`.
    pub(super) fn program(self, pass: PassKey) -> Result<Program> {
        let format = pass.format;
        Ok(match self {
            PipelineKind::Mesh(MeshPipeline {
                shading,
                lights,
                cull,
                format: vertex,
                per_sample,
                alpha_mask,
                attenuated,
                orthographic,
                maps,
                blend,
                shadow_taps,
            }) => {
                let passes = pass.outputs.any();
                let (vert, frag) = vertex.shaders(shading.interpolation, per_sample, passes, maps, shadow_taps > 0)?;
                let spec = vec![
                    (spec::MODEL, shading.model.spec_constant()),
                    (spec::RAW_OUTPUT, (format == FLOAT_FORMAT) as i32),
                    (spec::LIGHT_COUNT, lights as i32),
                    (spec::NORMAL_OCT, (vertex.normals == NormalFormat::Oct16) as i32),
                    (spec::ALPHA_MASK, alpha_mask as i32),
                    (spec::ATTENUATED, attenuated as i32),
                    (spec::PERSPECTIVE_EYE, !orthographic as i32),
                    (spec::BLEND, blend as i32),
                    (spec::SHADOW_TAPS, shadow_taps.max(1) as i32),
                ];
                (vert, frag, vertex.layout(), spec, cull)
            }
            // Silhouettes are a colour effect: they leave the output passes as drawn.
            PipelineKind::Edges => ("edge.vert.spv", "edge.frag.spv", edge_layout(), Vec::new(), Cull::None),
            // Depth only: no fragment stage.
            PipelineKind::Shadow { stride, .. } => {
                let f3 = vk::Format::R32G32B32_SFLOAT;
                let layout = VertexLayout {
                    stride,
                    attributes: vec![(0, f3, 0)],
                };
                ("shadow.vert.spv", "", layout, Vec::new(), Cull::None)
            }
        })
    }
}

/// Per-draw uniform block; mirrors `Draw` in shaders/common.glsl (std140, vec4/mat4 only).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct DrawUniforms {
    model: [f32; 16],
    view_proj: [f32; 16],
    normal_matrix: [f32; 16],
    light_vec: [[f32; 4]; MAX_LIGHTS],
    light_color: [[f32; 4]; MAX_LIGHTS],
    light_cone: [[f32; 4]; MAX_LIGHTS],
    ambient: [f32; 4],
    albedo: [f32; 4],
    specular: [f32; 4],
    gooch: [f32; 4],
    edge_color: [f32; 4],
    eye: [f32; 4],
    /// rgb: the share of the highlight colour a vertex colour scales.
    metal_tint: [f32; 4],
    /// rgb: the emissive colour, added before the clamp; w: the normal map's scale.
    emissive: [f32; 4],
    /// x: the object's index in the scene, the id pass's value.
    ids: [u32; 4],
}

/// `ASHADE_FAULT=shading-TERM-xF`: the GPU path uploads term TERM of the shading scaled by F
/// (`ambient` c_a, `albedo` c_r, `specular` the highlight colour, `exponent` p, `gooch` the
/// blend weights alpha and beta, `light` c_l, `shadow-bias` the shadow pass's depth bias), or
/// for `shadow-shift` moves the shadow lookups F texels along the map's x, a defect the
/// reference does not share. It
/// exists so that tests can show `ashade conform` failing on a deliberately broken renderer,
/// with defects below the per-pixel tolerance too. 1 for every other term.
#[cfg(feature = "fault-injection")]
pub(super) fn fault(term: &str) -> f32 {
    fault_set(term).unwrap_or(1.0)
}

/// The factor `ASHADE_FAULT` sets for `term`, if it names it.
#[cfg(feature = "fault-injection")]
pub(super) fn fault_set(term: &str) -> Option<f32> {
    static FAULT: std::sync::OnceLock<Option<(String, f32)>> = std::sync::OnceLock::new();
    let parsed = FAULT.get_or_init(|| {
        let v = std::env::var(crate::vk::faults::FAULT_ENV).ok()?;
        let (term, factor) = v.strip_prefix("shading-")?.split_once("-x")?;
        Some((term.to_string(), factor.parse().ok()?))
    });
    parsed.as_ref().filter(|(t, _)| t == term).map(|(_, f)| *f)
}

#[cfg(not(feature = "fault-injection"))]
pub(super) fn fault(_: &str) -> f32 {
    1.0
}

#[cfg(not(feature = "fault-injection"))]
pub(super) fn fault_set(_: &str) -> Option<f32> {
    None
}

fn rgb1(c: [f32; 3], w: f32) -> [f32; 4] {
    [c[0], c[1], c[2], w]
}

impl DrawUniforms {
    /// The block of `object`, the scene's object number `index`.
    pub(super) fn new(scene: &Scene, object: &Object, index: usize) -> Result<DrawUniforms> {
        let cam = &scene.camera;
        let aspect = scene.aspect();
        // Camera-relative in f64: subtract the eye before anything becomes f32.
        let model = DMat4::from_translation(-cam.eye) * object.transform;
        let normal = DMat4::from_mat3(object.normal_matrix()?);
        let (mut light_vec, mut light_color) = ([[0.0; 4]; MAX_LIGHTS], [[0.0; 4]; MAX_LIGHTS]);
        let mut light_cone = [[0.0; 4]; MAX_LIGHTS];
        for (k, light) in scene.lights.iter().take(MAX_LIGHTS).enumerate() {
            light_vec[k] = match (*light, light.position()) {
                (Light::Directional { direction, .. }, _) => direction.extend(0.0),
                (_, Some(position)) => (position - cam.eye).extend(1.0),
                (_, None) => DVec4::ZERO,
            }
            .as_vec4()
            .to_array();
            // w < 0: no falloff; else inverse-square windowed by 1 − d⁴ w (w = 1/range⁴).
            let falloff = match light.falloff() {
                Falloff::None => -1.0,
                Falloff::InverseSquare { range } => range.map_or(0.0, |r| r.powi(-4) as f32),
            };
            light_color[k] = rgb1(light.color().map(|c| c * fault("light")), falloff);
            // The spot cone as (axis · scale, offset): clamp(axis · (−l) scale + offset)², 1
            // for a light without a cone.
            light_cone[k] = match *light {
                Light::Spot {
                    direction,
                    inner_deg,
                    outer_deg,
                    ..
                } => {
                    let (inner, outer) = (inner_deg.to_radians().cos(), outer_deg.to_radians().cos());
                    let scale = 1.0 / (inner - outer).max(1e-3);
                    (direction * scale).extend(-outer * scale).as_vec4().to_array()
                }
                _ => [0.0, 0.0, 0.0, 1.0],
            };
        }
        let m = &object.material;
        let f32m = |m: DMat4| m.as_mat4().to_cols_array();
        Ok(DrawUniforms {
            model: f32m(model),
            view_proj: f32m(cam.view_projection(aspect)),
            normal_matrix: f32m(normal),
            light_vec,
            light_color,
            light_cone,
            // w: the roughness factor (with MATERIAL_MAPS).
            ambient: rgb1(
                scene.ambient.map(|a| a * fault("ambient")),
                m.maps.as_ref().map_or(0.0, |maps| maps.roughness),
            ),
            // w: the alpha cutoff (with ALPHA_MASK), or the alpha (with BLEND).
            // rgb: c_r, or with MATERIAL_MAPS what multiplies the base colour texture.
            albedo: rgb1(
                match (&m.maps, object.material_mapped()) {
                    (Some(maps), true) => maps.base,
                    _ => m.color,
                }
                .map(|c| c * fault("albedo")),
                m.alpha_cutoff.or(m.blend).unwrap_or(0.0),
            ),
            specular: rgb1(
                m.specular.map(|c| c * fault("specular")),
                m.shininess * fault("exponent"),
            ),
            gooch: [
                m.gooch.b,
                m.gooch.y,
                m.gooch.alpha * fault("gooch"),
                m.gooch.beta * fault("gooch"),
            ],
            edge_color: rgb1(object.silhouettes.map_or([0.0; 3], |s| s.color), 1.0),
            eye: cam.eye_vector(true).as_vec4().to_array(),
            // w: the metallic factor (with MATERIAL_MAPS).
            metal_tint: rgb1(m.metal_tint, m.maps.as_ref().map_or(0.0, |maps| maps.metallic)),
            // w: the normal map's scale (with NORMAL_MAP).
            emissive: rgb1(m.emissive, m.normal_map.as_ref().map_or(0.0, |n| n.scale)),
            ids: [index as u32, 0, 0, 0],
        })
    }
}

/// Bytes between consecutive objects' uniform blocks, on a device whose
/// `minUniformBufferOffsetAlignment` is `alignment`.
pub(crate) fn uniform_stride(alignment: u64) -> u64 {
    let align = alignment.max(16);
    (std::mem::size_of::<DrawUniforms>() as u64).div_ceil(align) * align
}

/// The float colour format: unclamped shading, read back for the tests.
pub(crate) const FLOAT_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// The colour attachment's format for `scene`.
pub(crate) fn output_format(scene: &Scene) -> vk::Format {
    match scene.output {
        OutputFormat::Unorm => vk::Format::R8G8B8A8_UNORM,
        OutputFormat::Srgb => vk::Format::R8G8B8A8_SRGB,
        OutputFormat::Float => FLOAT_FORMAT,
    }
}

/// The Vulkan flag for `n` samples per pixel, if `n` is a power of two up to 64.
pub(crate) fn sample_flags(n: u32) -> Option<vk::SampleCountFlags> {
    (n.is_power_of_two() && n <= 64).then(|| vk::SampleCountFlags::from_raw(n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shading::Preset;

    #[test]
    fn every_vertex_format_finds_shaders_that_build_rs_compiled() {
        use crate::shading::Interpolation;
        for interpolation in [Interpolation::Face, Interpolation::Vertex, Interpolation::Pixel] {
            let face = interpolation == Interpolation::Face;
            for face_point in [false, face] {
                for (textured, colors) in [(false, false), (true, false), (false, true), (true, true)] {
                    // A normal map is drawn only where lighting is per pixel.
                    let maps = [false, interpolation == Interpolation::Pixel];
                    let formats = [NormalFormat::F32, NormalFormat::Oct16].into_iter().zip(maps);
                    let deformations = [(false, false), (true, false), (false, true), (true, true)];
                    for ((normals, tangents), (skinned, morphed)) in formats.flat_map(|f| deformations.map(|d| (f, d)))
                    {
                        let f = VertexFormat {
                            face,
                            face_point,
                            textured,
                            colors,
                            tangents,
                            skinned,
                            morphed,
                            normals,
                        };
                        for (per_sample, passes) in [(false, false), (true, false), (false, true), (true, true)] {
                            // Material maps: lit per pixel, over a texture.
                            let maps = [false, interpolation == Interpolation::Pixel && textured];
                            for maps in maps.into_iter().take(1 + maps[1] as usize) {
                                for shadows in [false, true] {
                                    let (vert, frag) = f
                                        .shaders(interpolation, per_sample, passes, maps, shadows)
                                        .unwrap_or_else(|e| panic!("{f:?}, maps {maps}: {e}"));
                                    assert!(spirv(vert).is_some() && spirv(frag).is_some(), "{f:?}");
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_centroid_is_packed_only_where_the_lit_point_matters() {
        let flat = Preset::Flat.shading();
        let f32n = NormalFormat::F32;
        assert_eq!(VertexFormat::new(flat, false, false, f32n).layout().stride, 24);
        assert_eq!(VertexFormat::new(flat, true, false, f32n).layout().stride, 36);
        // A highlight needs the eye direction from the centroid even under distant lights.
        let face_phong = Shading {
            model: Model::Phong,
            ..flat
        };
        assert!(VertexFormat::new(face_phong, false, false, f32n).face_point);
        // Vertex and pixel shading never carry it.
        let gouraud = Preset::Gouraud.shading();
        assert!(!VertexFormat::new(gouraud, true, false, f32n).face_point);
        assert_eq!(
            VertexFormat::new(gouraud, true, false, NormalFormat::Oct16)
                .layout()
                .stride,
            16
        );
    }
}
