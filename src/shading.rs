//! The shading model as data: where lighting is evaluated × which lighting model, plus the
//! lecture's presets.
//!
//! Each distinct [`Shading`] becomes one `VkPipeline`; its fields reach the shaders as
//! specialization constants (`INTERP`, `MODEL`), never as uniforms.

use std::fmt;
use std::str::FromStr;

/// Where the lighting equation is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Interpolation {
    /// Once per triangle, with its face normal, at its centroid (flat shading).
    Face,
    /// At each vertex with the vertex normal; colours interpolated (Gouraud).
    Vertex,
    /// At each pixel with the interpolated, renormalised normal (Phong shading).
    Pixel,
}

/// Which lighting equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Model {
    /// c = c_r (c_a + c_l max(0, n·l)).
    Lambert,
    /// Lambert + c_l max(0, e·r)^p with r = −l + 2(l·n)n.
    Phong,
    /// Lambert + c_l (h·n)^p with h = (e+l)/|e+l|.
    BlinnPhong,
    /// Gooch cool-to-warm: k_cool = (0,0,b) + α c_r, k_warm = (y,y,0) + β c_r, blended by
    /// t = (1 + n·l)/2, plus a Phong highlight.
    Gooch,
    /// The lecture's example fragment shader: (0.1 c_l + max(n·l,0) c_l + 0.5 max(e·r,0)^32 c_l).
    Lecture,
}

impl Interpolation {
    /// The value of the `INTERP` specialization constant.
    pub fn spec_constant(self) -> i32 {
        self as i32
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

/// The lecture's named shading methods, as `--mode` takes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    /// Face × Lambert (slides 5–9).
    Flat,
}

impl Preset {
    /// Every preset, in the lecture's order.
    pub const ALL: [Preset; 1] = [Preset::Flat];

    /// The preset's name as `--mode` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Flat => "flat",
        }
    }

    /// What the preset means.
    pub fn shading(self) -> Shading {
        match self {
            Preset::Flat => Shading {
                interpolation: Interpolation::Face,
                model: Model::Lambert,
                textured: false,
            },
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Preset, String> {
        Preset::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| {
            let names: Vec<_> = Preset::ALL.iter().map(|p| p.name()).collect();
            format!("unknown mode {s:?}; expected one of: {}", names.join(", "))
        })
    }
}
