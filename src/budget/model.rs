//! The error and cost models the budget predicts with. Their constants are fitted by the lab
//! (`ashade-lab fit`) to the bench runs committed in `docs/bench/` and compiled in from
//! `fitted.rs`; nothing is fitted at render time.
//!
//! The error is the RMSE over the whole image against the box-filtered exact surface (the
//! bench's `rmse`). For a sphere of projected radius R pixels in a W×H image, with n stacks
//! (2n slices) and s samples per pixel, its square is modelled as the sum of four parts:
//!
//! ```text
//! RMSE² = F²                                  8-bit rounding, uniform ±½ step
//!       + λ (πR²/WH) · (A n^-q)²              shading inside the outline
//!       + (2πR/WH) · E_s                      aliasing along the outline, per outline pixel
//!       + λ (2πR/WH) · G · sag^k              the polygon's outline off the circle,
//!                                             sag = R (1 − cos(π / 2n)) pixels
//! ```
//!
//! A and q come from the shading error alone (one sample, the pixels both images cover). The
//! other terms are fitted over many views of the sphere; λ ≥ 1 lifts the shading and polygon
//! terms so that a coarse tessellation is predicted at or above what most views measure (the
//! budget takes the coarsest level predicted within it, which is where a prediction too low
//! lands). Each mode is fitted on its own; the torus uses the sphere's constants, R its
//! bounding sphere's projection. docs/bench/error-model.md gives the fit and how well it holds.

use crate::metrics::EIGHT_BIT_FLOOR;

/// Where an object lands in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The object's projected radius, pixels.
    pub radius_px: f64,
}

/// The bench's sphere (radius 1 at distance 3, a 45° field of view) projected into an image
/// `height` pixels high: its radius in pixels.
pub fn canonical_radius_px(height: u32) -> f64 {
    let angular = (1.0f64 / 3.0).asin();
    0.5 * height as f64 * angular.tan() / 22.5f64.to_radians().tan()
}

impl View {
    /// The bench's sphere in a `width`×`height` image.
    pub fn canonical(width: u32, height: u32) -> View {
        View {
            width,
            height,
            radius_px: canonical_radius_px(height),
        }
    }

    /// (πR²/WH, 2πR/WH): the image fractions inside the outline and along it.
    pub fn fractions(self) -> (f64, f64) {
        let area = self.width as f64 * self.height as f64;
        let r = self.radius_px;
        (
            std::f64::consts::PI * r * r / area,
            2.0 * std::f64::consts::PI * r / area,
        )
    }
}

/// How far, in pixels, a sphere of `stacks` stacks and projected radius `radius_px` sags off
/// its circle between two slices.
pub fn sag(radius_px: f64, stacks: u32) -> f64 {
    radius_px * (1.0 - (std::f64::consts::PI / (2.0 * stacks as f64)).cos())
}

/// The fitted constants of one mode (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ModeModel {
    /// Mode (preset name).
    pub mode: String,
    /// Shading error at one stack, A.
    pub a: f64,
    /// Shading error's order, q.
    pub order: f64,
    /// Outline aliasing per outline pixel, per sample count: (s, E_s).
    pub edge: Vec<(u32, f64)>,
    /// The polygon-outline term's gain, G.
    pub sag_gain: f64,
    /// Its power, k.
    pub sag_power: f64,
    /// The lift of the shading and polygon terms, λ.
    pub lift: f64,
    /// The configurations fitted.
    pub points: usize,
}

impl ModeModel {
    /// The predicted RMSE of `stacks` stacks at `samples` per pixel in `view`.
    pub fn predict(&self, stacks: u32, samples: u32, view: View) -> f64 {
        self.predict_surface(stacks as f64, sag(view.radius_px, stacks), samples, view, 1.0)
    }

    /// The predicted RMSE of a surface that shades as a sphere of `stacks` stacks (any
    /// positive value; infinite for the reference surface itself) and whose outline lies up
    /// to `deviation_px` pixels off the reference's, with `outline_scale` times the outline
    /// of the sphere of its projected radius: the sphere's form applied to a level of detail
    /// of a mesh.
    pub fn predict_surface(&self, stacks: f64, deviation_px: f64, samples: u32, view: View, outline_scale: f64) -> f64 {
        let (aliasing, body) = self.terms(stacks, deviation_px, samples, view, outline_scale);
        (EIGHT_BIT_FLOOR * EIGHT_BIT_FLOOR + aliasing + self.lift * body)
            .max(0.0)
            .sqrt()
    }

    /// The MSE of the outline's aliasing, and that of the shading and the polygon before the
    /// lift.
    pub fn terms(&self, stacks: f64, deviation_px: f64, samples: u32, view: View, outline_scale: f64) -> (f64, f64) {
        let (inside, outline) = view.fractions();
        let outline = outline * outline_scale;
        let shading = self.a * stacks.powf(-self.order);
        let polygon = self.sag_gain * deviation_px.max(0.0).powf(self.sag_power);
        (
            outline * self.edge_term(samples),
            inside * shading * shading + outline * polygon,
        )
    }

    /// The outline's aliasing per outline pixel at `samples`, E_s; a sample count between two
    /// measured ones takes the nearer-below's.
    pub fn edge_term(&self, samples: u32) -> f64 {
        self.edge
            .iter()
            .filter(|(s, _)| *s <= samples.max(1))
            .max_by_key(|(s, _)| *s)
            .or(self.edge.first())
            .map_or(0.0, |e| e.1)
    }
}

/// One mode model per mode.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorModel {
    /// Per mode (the torus and OBJ meshes borrow them).
    pub modes: Vec<ModeModel>,
}

impl ErrorModel {
    /// The model of `mode`, if it was fitted.
    pub fn mode(&self, mode: &str) -> Option<&ModeModel> {
        self.modes.iter().find(|m| m.mode == mode)
    }
}

/// How a mode's levels of detail of a real mesh err against its full mesh:
///
/// ```text
/// RMSE² = F² + (L/WH)·γ·E_s + (πR²/WH)·c·x^p
/// ```
///
/// L is the silhouette's projected length (the sphere's 2πR scaled by the mesh's outline
/// scale), E_s the sphere model's, and x = ε·D/ρ the level's error as a fraction of the
/// mesh's bounding radius (0 for the full mesh). γ is what the outline carries against the
/// sphere's prediction for that length; c and p a log-log fit of each level's MSE above the
/// full mesh's, raised so that most levels are predicted at or above what they measured.
#[derive(Clone, Debug, PartialEq)]
pub struct LodModel {
    /// Mode (preset name).
    pub mode: String,
    /// γ.
    pub outline_gain: f64,
    /// c.
    pub gain: f64,
    /// p.
    pub power: f64,
    /// Levels the fit used.
    pub points: usize,
}

impl LodModel {
    /// This level's share of the image's MSE above the floor: the outline's aliasing at
    /// `samples` (with `sphere`'s terms) plus the level's own, at relative error `relative`.
    pub fn share(&self, sphere: &ModeModel, relative: f64, samples: u32, view: View, outline_scale: f64) -> f64 {
        let (inside, outline) = view.fractions();
        let aliasing = outline * outline_scale * self.outline_gain * sphere.edge_term(samples);
        let own = if relative > 0.0 {
            inside * self.gain * relative.powf(self.power)
        } else {
            0.0
        };
        aliasing + own
    }
}

/// The predicted frame time, in the bench's milliseconds on its device:
/// `fixed + per_px · pixels·samples + per_tri · triangles + per_tri_sample · triangles·samples`
/// (pixels and triangles in millions). The last term is there because a triangle costs more
/// to rasterise at more samples. Only the order of the candidates matters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostModel {
    /// A frame's fixed cost.
    pub fixed: f64,
    /// Per million pixel samples.
    pub per_px: f64,
    /// Per million triangles.
    pub per_tri: f64,
    /// Per million triangles, per sample.
    pub per_tri_sample: f64,
}

impl CostModel {
    /// The predicted frame time of `pixels` at `samples` with `triangles`.
    pub fn frame_ms(&self, pixels: f64, samples: f64, triangles: f64) -> f64 {
        let (px, tri) = (pixels / 1e6, triangles / 1e6);
        self.fixed + self.per_px * px * samples + self.per_tri * tri + self.per_tri_sample * tri * samples
    }

    /// What shading every sample adds: taken as the pixel term again (not fitted: the bench
    /// has no such rows).
    pub fn per_sample_shading_ms(&self, pixels: f64, samples: f64) -> f64 {
        self.per_px * pixels / 1e6 * samples
    }
}

/// How a shadow map's edges err against the exact shadows, for one PCF kernel:
///
/// ```text
/// MSE = Σ over the shadow edges  w · G · (τ / N)^p
/// ```
///
/// w is an edge's weight (its length on screen times the squared colour the shadow takes
/// away, over W·H; [`super::ShadowEdge`]), τ/N the width of one map texel at the edge in
/// pixels for an N² map. G and p are a log-log fit of the bench's shadow rows, G then raised
/// so that most rows are predicted at or above what they measured.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowKernel {
    /// PCF taps along a side (1: the hardware's 2×2 filter alone).
    pub kernel: u32,
    /// G.
    pub gain: f64,
    /// p.
    pub power: f64,
    /// Rows the fit used.
    pub points: usize,
}

/// What shadow maps add to a frame, in the bench's milliseconds on its device:
/// `views · (per_view + per_mtexel · N²/10⁶) + per_mpixel_tap · W·H/10⁶ · K²`. It is added to
/// [`CostModel`]'s frame time, so both are fitted on one device and build profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowCost {
    /// Per light view drawn.
    pub per_view: f64,
    /// Per million texels of a view's map (cleared and rasterised).
    pub per_mtexel: f64,
    /// Per million pixels, per PCF tap.
    pub per_mpixel_tap: f64,
}

impl ShadowCost {
    /// The predicted added time of `views` views of N² (`resolution`) sampled through a K×K
    /// (`kernel`) filter over `pixels`.
    pub fn frame_ms(&self, views: usize, resolution: u32, kernel: u32, pixels: f64) -> f64 {
        let texels = resolution as f64 * resolution as f64 / 1e6;
        views as f64 * (self.per_view + self.per_mtexel * texels)
            + self.per_mpixel_tap * pixels / 1e6 * (kernel * kernel) as f64
    }
}
