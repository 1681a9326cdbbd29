//! The shading model as data: where lighting is evaluated × which lighting model, plus the
//! lecture's presets.
//!
//! Each distinct [`Shading`] becomes one `VkPipeline`: its interpolation picks the shader
//! variant, its model the `MODEL` specialization constant — never a uniform.

use std::fmt;

pub use crate::names::{name_of, parse_name};

named! {
    /// Where the lighting equation is evaluated.
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
    pub enum Interpolation {
        /// Once per triangle, with its face normal, at its centroid (flat shading).
        Face = "face",
        /// At each vertex with the vertex normal; colours interpolated (Gouraud).
        Vertex = "vertex",
        /// At each pixel with the interpolated, renormalised normal (Phong shading).
        Pixel = "pixel",
    }
}

named! {
    /// Which lighting equation.
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
    pub enum Model {
        /// c = c_r (c_a + c_l max(0, n·l)).
        Lambert = "lambert",
        /// Lambert + c_l max(0, e·r)^p with r = −l + 2(l·n)n.
        Phong = "phong",
        /// Lambert + c_l (h·n)^p with h = (e+l)/|e+l|.
        BlinnPhong = "blinn-phong",
        /// Gooch cool-to-warm: k_cool = (0,0,b) + α c_r, k_warm = (y,y,0) + β c_r, blended by
        /// t = (1 + n·l)/2, plus a Phong highlight.
        Gooch = "gooch",
        /// The lecture's example fragment shader: (0.1 c_l + max(n·l,0) c_l + 0.5 max(e·r,0)^32 c_l).
        Lecture = "lecture",
        /// The colour alone, c = c_r, whatever the lights (glTF's `KHR_materials_unlit`).
        Unlit = "unlit",
    }
}

impl Model {
    /// The value of the `MODEL` specialization constant.
    pub fn spec_constant(self) -> i32 {
        self as i32
    }
}

/// One shading configuration: what a pipeline is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Shading {
    /// Where lighting is evaluated.
    pub interpolation: Interpolation,
    /// Which equation.
    pub model: Model,
    /// Multiply by a texture (needs texture coordinates).
    pub textured: bool,
}

/// Silhouette edges drawn over the shaded surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Silhouettes {
    /// Line width in pixels (above 1 needs the device's `wideLines`).
    pub width: f32,
    /// Line colour.
    pub color: [f32; 3],
}

impl Default for Silhouettes {
    fn default() -> Silhouettes {
        Silhouettes {
            width: 2.0,
            color: [0.0; 3],
        }
    }
}

named! {
    /// The lecture's named shading methods, as `--mode` takes them.
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
    pub enum Preset {
        /// Face × Lambert (slides 5–9).
        Flat = "flat",
        /// Vertex × Lambert, colours interpolated barycentrically (slides 10–11).
        Gouraud = "gouraud",
        /// Pixel × Phong: normals interpolated and renormalised per pixel (slides 12–18).
        Phong = "phong",
        /// Pixel × Blinn-Phong: the lecture's final equation (slides 15–17).
        BlinnPhong = "blinn-phong",
        /// Pixel × the lecture's example fragment shader, times a texture (slides 19–20).
        Textured = "textured",
        /// Pixel × Gooch cool-to-warm, with silhouettes (slide 21).
        Gooch = "gooch",
    }
}

impl Preset {
    /// Every preset, in the lecture's order.
    pub const ALL: [Preset; 6] = [
        Preset::Flat,
        Preset::Gouraud,
        Preset::Phong,
        Preset::BlinnPhong,
        Preset::Textured,
        Preset::Gooch,
    ];

    /// The preset's name as `--mode` spells it.
    pub fn name(self) -> String {
        name_of(&self)
    }

    /// What the preset means.
    pub fn shading(self) -> Shading {
        let (interpolation, model, textured) = match self {
            Preset::Flat => (Interpolation::Face, Model::Lambert, false),
            Preset::Gouraud => (Interpolation::Vertex, Model::Lambert, false),
            Preset::Phong => (Interpolation::Pixel, Model::Phong, false),
            Preset::BlinnPhong => (Interpolation::Pixel, Model::BlinnPhong, false),
            Preset::Textured => (Interpolation::Pixel, Model::Lecture, true),
            Preset::Gooch => (Interpolation::Pixel, Model::Gooch, false),
        };
        Shading {
            interpolation,
            model,
            textured,
        }
    }

    /// Whether the preset draws silhouette edges (only Gooch's artistic shading does).
    pub fn silhouettes(self) -> bool {
        self == Preset::Gooch
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}
