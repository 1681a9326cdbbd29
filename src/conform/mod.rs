//! The conformance suite as a library: one list of cases that `tests/conformance.rs` and
//! `ashade conform` both run, so the two cannot drift.
//!
//! Every case renders on the device and compares with the f64 reference (`crate::reference`)
//! under a stated tolerance; each gives [`Status::Pass`], [`Status::Fail`] (with the expected,
//! actual and difference images) or [`Status::NotSupported`] naming what the device lacks.
//! The cases, by name:
//! - `matrix.<mode>.<shape>.<lights>.1x`: every mode × {sphere, torus, cube, spot (OBJ + MTL +
//!   texture)} × {distant, point, two lights}, against the reference rasteriser;
//! - `msaa.<mode>.sphere.distant.<N>x`: N = 2, 4, …, 64, against the exact sphere box-filtered
//!   over 8 × 8 points per pixel;
//! - `output.<unorm|srgb>.sphere.blinn-phong.1x`: the two 8-bit encodings;
//! - `extremes.<n>-<what>.1x`: the cases of shared/extremes.md that have a reference image;
//! - `gltf.<material|gooch>.sphere.<camera>.1x`: a built-in GLB (assets/conform) through the
//!   glTF path: its metallic-roughness material mapped, its spot and distant lights, and its
//!   perspective or orthographic camera;
//! - `shadows.<light>.<mode>.1x`: shadow maps against the reference's exact shadow rays, a
//!   sphere (or a torus) over a plane under each light kind and a grazing one (`shadows`):
//!   within the band of a shadow edge the map's texels allow, a pixel may lie anywhere
//!   between its shadowed and its lit colour; elsewhere the tolerance above holds.
//!
//! Tolerances, and the Vulkan rules they rest on ([`Tolerance`], docs/conformance.md):
//! - 4/255 per channel: ±1 from float → UNORM rounding (either way is allowed), ±1 from f32
//!   pow/normalize (exp2/log2 within 3 ULP, inversesqrt 2 ULP, amplified near a p = 32
//!   highlight), and bilinear filtering with `subTexelPrecisionBits` ≥ 4 (up to half a step
//!   across a checker edge) on textured modes.
//! - within 1 px (VK-GL-CTS position deviation, both ways): vertices snap to
//!   2^-subPixelPrecisionBits of a pixel (≥ 4 bits), so a pixel centre within that distance of
//!   an edge may fall on either side; the edge moves by less than one pixel.
//! - FLIP mean ≤ 0.01: a correct render measures about 0.001 and every shading mutation
//!   tried gives more than 0.02.

pub mod shadows;
mod spot;

use std::time::{Duration, Instant};

use glam::{DMat4, DQuat, DVec3, EulerRot};
use image::RgbImage;

use crate::metrics::{
    image_error_stats, srgb_encode, threshold_compare, threshold_compare_at_edges, unorm8, EdgeLeeway,
};
use crate::names::Named as _;
use crate::reference::{exact_supersampled, rasterize_with_margin};
use crate::scene::{Light, MeshSource, OutputFormat};
use crate::shading::{name_of, Preset};
use crate::{Renderer, Result, Scene};

/// What a case must meet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Largest per-channel difference, in 8-bit steps, after the position deviation.
    pub threshold: u8,
    /// How far, in pixels, a feature may move (Chebyshev, both ways).
    pub deviation: u32,
    /// Largest FLIP mean over the image.
    pub flip: f64,
}

/// The matrix's, outputs' and extremes' tolerance (see the module's documentation).
pub const IMAGE_TOLERANCE: Tolerance = Tolerance {
    threshold: 4,
    deviation: 1,
    flip: 0.01,
};

named! {
    /// The mesh a matrix case draws.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Shape {
        /// The canonical unit sphere, 24 stacks.
        Sphere = "sphere",
        /// The torus, 16 segments, tilted 40°.
        Torus = "torus",
        /// The cube, turned to show three faces.
        Cube = "cube",
        /// Spot (Keenan Crane, CC0): an OBJ with an MTL and its texture, built into the binary.
        Spot = "spot",
    }
}

named! {
    /// The lights a case shines.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Lights {
        /// The canonical distant light toward normalize(1, 1, 1), colour 0.8.
        Distant = "distant",
        /// A point light up, right and in front of the target, colour 0.8.
        Point = "point",
        /// Both, colour 0.5 each: the sum over lights.
        Two = "two",
    }
}

impl Lights {
    fn of(self, scene: &Scene) -> Vec<Light> {
        let target = scene.camera.target;
        let d = (scene.camera.eye - target).length();
        let distant = |c: f32| Light::Directional {
            direction: DVec3::ONE.normalize(),
            color: [c; 3],
        };
        let point = |c: f32| Light::Point {
            position: target + DVec3::ONE * d,
            color: [c; 3],
            falloff: crate::scene::Falloff::None,
        };
        match self {
            Lights::Distant => vec![distant(0.8)],
            Lights::Point => vec![point(0.8)],
            Lights::Two => vec![distant(0.5), point(0.5)],
        }
    }
}

/// An extreme case of shared/extremes.md with a reference image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extreme {
    /// 20: scale (1, 1, 0.001): normals by the inverse-transpose.
    NonUniformScale,
    /// 22: the object and the camera both 1e7 from the origin.
    FarFromOrigin,
    /// 24: light colour 5 and ambient 2: the documented clamp.
    Overbright,
}

#[derive(Clone, Debug, PartialEq)]
enum Spec {
    Matrix {
        preset: Preset,
        shape: Shape,
        lights: Lights,
    },
    Msaa {
        preset: Preset,
        samples: u32,
    },
    Output {
        format: OutputFormat,
    },
    Extreme(Extreme),
    Gltf {
        /// `None`: the materials' own mode.
        preset: Option<Preset>,
        camera: &'static str,
    },
    Shadow {
        case: shadows::ShadowCase,
        preset: Preset,
    },
}

/// One conformance case.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Its name, as listed and reported: `group.mode.shape.lights.Nx`.
    pub name: String,
    spec: Spec,
}

/// The MSAA sample counts listed: every count Vulkan defines (those a device lacks are
/// NotSupported).
pub const MSAA_COUNTS: [u32; 6] = [2, 4, 8, 16, 32, 64];

/// Every case, in a fixed order.
pub fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    for preset in Preset::ALL {
        for &shape in Shape::VALUES {
            for &lights in Lights::VALUES {
                out.push(Case {
                    name: format!("matrix.{}.{}.{}.1x", preset.name(), name_of(&shape), name_of(&lights)),
                    spec: Spec::Matrix { preset, shape, lights },
                });
            }
        }
    }
    for preset in [Preset::Phong, Preset::Gooch] {
        for samples in MSAA_COUNTS {
            out.push(Case {
                name: format!("msaa.{}.sphere.distant.{samples}x", preset.name()),
                spec: Spec::Msaa { preset, samples },
            });
        }
    }
    for (name, format) in [("unorm", OutputFormat::Unorm), ("srgb", OutputFormat::Srgb)] {
        out.push(Case {
            name: format!("output.{name}.sphere.blinn-phong.1x"),
            spec: Spec::Output { format },
        });
    }
    for (name, e) in [
        ("20-non-uniform-scale", Extreme::NonUniformScale),
        ("22-far-from-origin", Extreme::FarFromOrigin),
        ("24-overbright", Extreme::Overbright),
    ] {
        out.push(Case {
            name: format!("extremes.{name}.1x"),
            spec: Spec::Extreme(e),
        });
    }
    for (preset, camera) in [
        (None, "perspective"),
        (None, "orthographic"),
        (Some(Preset::Gooch), "orthographic"),
    ] {
        out.push(Case {
            name: format!(
                "gltf.{}.sphere.{camera}.1x",
                preset.map_or("material".into(), Preset::name)
            ),
            spec: Spec::Gltf { preset, camera },
        });
    }
    for (name, case, preset) in shadows::cases() {
        out.push(Case {
            name,
            spec: Spec::Shadow { case, preset },
        });
    }
    out
}

/// The shadow settings of the `shadows.*` cases: coarse maps, the hardware's 2 × 2 filter
/// alone (the narrowest band, so a map one texel off fails), every light casting.
pub fn case_shadows() -> crate::scene::Shadows {
    crate::scene::Shadows {
        resolution: shadows::CASE_RESOLUTION,
        kernel: 1,
        ..Default::default()
    }
}

/// The built-in GLB of the `gltf.*` cases: the canonical sphere (24 stacks) with a mapped
/// material, a spot and a distant light, and two cameras (made by `ashade-lab export` from
/// assets/conform/sphere.json).
const CONFORM_GLB: &[u8] = include_bytes!("../../assets/conform/sphere.glb");

fn gltf_scene(preset: Option<Preset>, camera: &str) -> Result<Scene> {
    let path = std::path::Path::new("built-in conform/sphere.glb");
    let policy = crate::paths::PathPolicy::confined_to_folder_of(path);
    let mut s = crate::import::gltf::load_bytes(path, CONFORM_GLB, &policy)?;
    s.use_camera(camera)?;
    s.size = (128, 128);
    if let Some(p) = preset {
        s.set_preset(p);
    }
    Ok(s)
}

impl Case {
    /// Samples per pixel the case renders with.
    pub fn samples(&self) -> u32 {
        match self.spec {
            Spec::Msaa { samples, .. } => samples,
            _ => 1,
        }
    }

    /// The tolerance the case is held to, in words (for the report).
    pub fn tolerance(&self) -> String {
        match self.spec {
            Spec::Msaa { samples, .. } => format!(
                "inside the outline {}/255 of the exact centres; image RMSE at most 1.25/√{samples} of a \
                 perfect one-sample image's, plus 0.001",
                MSAA_INSIDE_STEPS
            ),
            _ => {
                let t = IMAGE_TOLERANCE;
                format!("{}/255 within {} px, FLIP mean ≤ {}", t.threshold, t.deviation, t.flip)
            }
        }
    }

    /// Renders the case on `r` and compares it with its reference.
    pub fn run(&self, r: &mut Renderer) -> Result<Outcome> {
        let start = Instant::now();
        let samples = self.samples();
        if !r.supported_sample_counts().contains(&samples) {
            let offered: Vec<String> = r.supported_sample_counts().iter().map(|n| n.to_string()).collect();
            return Ok(Outcome::not_supported(
                format!(
                    "{samples} samples: not in framebufferColorSampleCounts ∩ framebufferDepthSampleCounts \
                     (the device offers {})",
                    offered.join(", ")
                ),
                start,
            ));
        }
        let scene = match &self.spec {
            Spec::Matrix { preset, shape, lights } => {
                let mut s = shape_scene(*shape)?;
                s.lights = lights.of(&s);
                s.set_preset(*preset);
                Some(s)
            }
            Spec::Output { format } => {
                let mut s = shape_scene(Shape::Sphere)?;
                s.set_preset(Preset::BlinnPhong);
                s.output = *format;
                Some(s)
            }
            Spec::Msaa { .. } => None,
            Spec::Extreme(e) => Some(extreme_scene(*e)?),
            Spec::Gltf { preset, camera } => Some(gltf_scene(*preset, camera)?),
            Spec::Shadow { case, preset } => Some(shadows::scene(*case, *preset, case_shadows())?),
        };
        // Silhouettes wider than 1 px need the wideLines feature.
        let widest = r.device().max_line_width();
        let wide = scene
            .iter()
            .flat_map(|s| &s.objects)
            .filter_map(|o| o.silhouettes)
            .map(|l| l.width);
        if let Some(width) = wide.into_iter().find(|&w| w > widest) {
            return Ok(Outcome::not_supported(
                format!("wideLines: silhouettes {width} px wide, the device draws at most {widest} px"),
                start,
            ));
        }
        let mut outcome = match (&self.spec, scene) {
            (Spec::Msaa { preset, samples }, _) => msaa(r, *preset, *samples)?,
            (_, Some(s)) => compare_with_raster(r, &s)?,
            (_, None) => return Err(crate::Error::Internal(format!("case {} has no scene", self.name))),
        };
        outcome.time = start.elapsed();
        Ok(outcome)
    }
}

/// A case's result.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Status {
    /// Within its tolerance.
    Pass,
    /// Past it.
    Fail,
    /// The device lacks what the case needs (named in the outcome's detail).
    NotSupported,
}

/// What a case gave.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Pass, Fail or NotSupported.
    pub status: Status,
    /// The figures (`max 2/255, 0 px beyond, FLIP 0.0012`), or what the device lacks.
    pub detail: String,
    /// Expected, actual and difference (failed pixels red), for a failure.
    pub images: Option<[RgbImage; 3]>,
    /// Wall time of the case, render and reference.
    pub time: Duration,
    /// How far inside its bias bound the nearest tile-channel lies, 8-bit steps (negative:
    /// outside); `None` where the case bounds no bias.
    pub bias_margin: Option<f64>,
}

impl Outcome {
    fn not_supported(detail: String, start: Instant) -> Outcome {
        Outcome {
            status: Status::NotSupported,
            detail,
            images: None,
            time: start.elapsed(),
            bias_margin: None,
        }
    }
}

fn asset_transform(scale: f64, rotation: DQuat) -> DMat4 {
    DMat4::from_scale_rotation_translation(DVec3::splat(scale), rotation, DVec3::ZERO)
}

/// The canonical scene at 128² with its sphere replaced by `shape` (what the matrix draws,
/// before its lights and mode are set).
pub fn shape_scene(shape: Shape) -> Result<Scene> {
    let mut scene = match shape {
        Shape::Spot => spot::scene()?,
        _ => Scene::lecture_sphere(24)?,
    };
    scene.size = (128, 128);
    let o = &mut scene.objects[0];
    match shape {
        Shape::Torus => {
            o.source = MeshSource::Torus { segments: 16 };
            o.mesh = std::sync::Arc::new(crate::mesh::torus(16)?);
            // Scaled to stay inside the frame: the position deviation cannot look past the
            // image border, where a sliver covered in f32 but not in f64 has no neighbour.
            o.transform = asset_transform(0.8, DQuat::from_rotation_x(40f64.to_radians()));
        }
        Shape::Cube => {
            o.source = MeshSource::Cube;
            o.mesh = std::sync::Arc::new(crate::mesh::cube());
            let r = DQuat::from_euler(EulerRot::ZYX, 0.0, 35f64.to_radians(), 25f64.to_radians());
            o.transform = asset_transform(0.7, r);
        }
        Shape::Sphere | Shape::Spot => {}
    }
    Ok(scene)
}

fn extreme_scene(e: Extreme) -> Result<Scene> {
    let mut s = Scene::lecture_sphere(32)?;
    s.size = (96, 96);
    match e {
        Extreme::NonUniformScale => {
            s.set_preset(Preset::Phong);
            s.objects[0].transform = DMat4::from_scale(DVec3::new(1.0, 1.0, 0.001));
        }
        Extreme::FarFromOrigin => {
            s.set_preset(Preset::BlinnPhong);
            let offset = DVec3::splat(1e7);
            s.camera.eye += offset;
            s.camera.target += offset;
            s.objects[0].transform = DMat4::from_translation(offset);
            s.lights = vec![Light::Point {
                position: DVec3::new(2.0, 2.0, 2.0) + offset,
                color: [0.8; 3],
                falloff: crate::scene::Falloff::None,
            }];
        }
        Extreme::Overbright => {
            s.set_preset(Preset::Phong);
            s.lights = vec![Light::Directional {
                direction: DVec3::ONE.normalize(),
                color: [5.0; 3],
            }];
            s.ambient = [2.0; 3];
        }
    }
    Ok(s)
}

/// The 8 bits `format` stores for reference colour `c` (sRGB: IEC 61966-2-1).
fn encode(c: DVec3, format: OutputFormat) -> [u8; 3] {
    let f = |v: f64| {
        if format == OutputFormat::Srgb {
            srgb_encode(v)
        } else {
            v
        }
    };
    [unorm8(f(c.x)), unorm8(f(c.y)), unorm8(f(c.z))]
}

/// How far, in pixels, a device's edge may sit from the exact one: vertices snap to
/// 2^-subPixelPrecisionBits of a pixel, and the f32 vertex transform adds well under 2^-10.
pub fn edge_margin(sub_pixel_precision_bits: u32) -> f64 {
    0.5f64.powi(sub_pixel_precision_bits.min(16) as i32) + 0.5f64.powi(10)
}

/// Renders `s` on `r` and holds it to the reference rasteriser under [`IMAGE_TOLERANCE`],
/// with edge leeway, the tile bias bound, and for a shadowed scene its shadow bands
/// ([`judge_shadowed`]): what every case but the MSAA ones runs.
pub fn compare_with_raster(r: &mut Renderer, s: &Scene) -> Result<Outcome> {
    let margin = edge_margin(r.device().limits().sub_pixel_precision_bits);
    let actual = r.render(s)?.to_rgb8();
    let reference = rasterize_with_margin(s, margin);
    let (w, h) = s.size;
    let expected = RgbImage::from_fn(w, h, |x, y| {
        image::Rgb(encode(reference.strict.color[(y * w + x) as usize], s.output))
    });
    let alternatives: Vec<Vec<[u8; 3]>> = (reference.alternatives.iter())
        .map(|cs| cs.iter().map(|&c| encode(c, s.output)).collect())
        .collect();
    let leeway = EdgeLeeway {
        alternatives: &alternatives,
    };
    let mut outcome = match &reference.shadows {
        None => judge(&actual, &expected, Some(leeway), IMAGE_TOLERANCE),
        Some(bands) => judge_shadowed(&actual, &expected, leeway, bands, s.output, IMAGE_TOLERANCE),
    };
    let in_band = |i: usize| reference.shadows.as_ref().is_some_and(|b| b.band[i]);
    if s.output != OutputFormat::Float {
        // Interior: covered, no edge in doubt, and within the per-pixel threshold (a pixel
        // matched only through the position deviation, where a line ends a pixel off, is that
        // rule's to judge).
        let t = IMAGE_TOLERANCE.threshold;
        let interior: Vec<bool> = (0..reference.alternatives.len())
            .map(|i| {
                let (x, y) = (i as u32 % s.size.0, i as u32 / s.size.0);
                let (a, e) = (actual.get_pixel(x, y), expected.get_pixel(x, y));
                reference.strict.covered[i]
                    && reference.alternatives[i].is_empty()
                    && !in_band(i)
                    && (0..3).all(|c| a[c].abs_diff(e[c]) <= t)
            })
            .collect();
        let b = bias(&actual, &reference.strict.color, &interior, s.output);
        if let Some((largest, worst)) = b {
            outcome.bias_margin = Some(worst.slack);
            outcome.detail.push_str(&format!(
                ", tile bias {:+.2}/255 in [{:+.2}, {:+.2}]",
                largest.mean, largest.lo, largest.hi
            ));
            if worst.slack < 0.0 {
                outcome.detail.push_str(&format!(
                    " but {:+.2}/255 outside [{:+.2}, {:+.2}] at tile ({}, {})",
                    worst.mean, worst.lo, worst.hi, worst.x, worst.y
                ));
                if outcome.status == Status::Pass {
                    outcome.status = Status::Fail;
                    let (w, h) = s.size;
                    let mut marked = actual.clone();
                    for y in worst.y..(worst.y + BIAS_TILE).min(h) {
                        for x in worst.x..(worst.x + BIAS_TILE).min(w) {
                            marked.put_pixel(x, y, image::Rgb([255, 0, 0]));
                        }
                    }
                    outcome.images = Some([expected, actual, marked]);
                }
            }
        }
    }
    Ok(outcome)
}

/// The side of the square tiles the bias is bounded over, pixels.
const BIAS_TILE: u32 = 8;
/// Interior pixels a tile needs for its bias to be bounded.
const BIAS_MIN_PIXELS: usize = 16;
/// What the device's fp32 shading may add to a tile's mean, in 8-bit steps (docs/conformance.md).
const BIAS_ARITHMETIC: f64 = 0.05;

/// The tile whose mean signed difference sits closest to (or furthest past) the bound.
#[derive(Clone, Copy, Debug)]
struct BiasTile {
    x: u32,
    y: u32,
    mean: f64,
    lo: f64,
    hi: f64,
    /// Distance inside the nearer bound, steps; negative: outside.
    slack: f64,
}

/// The mean signed difference device − reference, per channel and per 8 × 8 tile of interior
/// pixels, against what the conversion to 8 bits allows: Vulkan returns either integer
/// nearest the exact r = 255 c (r itself where it is one), so a pixel's error is −frac(r) or
/// 1 − frac(r), and a tile's mean lies in [−mean frac, mean (1 − frac)], widened by the
/// arithmetic's share. Gives the tile-channel of the largest |mean| and the one nearest to (or
/// furthest past) its bound, or `None` when no tile has enough interior pixels.
fn bias(
    actual: &RgbImage,
    reference: &[DVec3],
    interior: &[bool],
    format: OutputFormat,
) -> Option<(BiasTile, BiasTile)> {
    let (w, h) = actual.dimensions();
    let exact = |c: f64| {
        let v = c.clamp(0.0, 1.0);
        255.0
            * if format == OutputFormat::Srgb {
                srgb_encode(v)
            } else {
                v
            }
    };
    let (mut worst, mut largest): (Option<BiasTile>, Option<BiasTile>) = (None, None);
    for ty in (0..h).step_by(BIAS_TILE as usize) {
        for tx in (0..w).step_by(BIAS_TILE as usize) {
            let pixels: Vec<(u32, u32)> = (ty..(ty + BIAS_TILE).min(h))
                .flat_map(|y| (tx..(tx + BIAS_TILE).min(w)).map(move |x| (x, y)))
                .filter(|&(x, y)| interior[(y * w + x) as usize])
                .collect();
            if pixels.len() < BIAS_MIN_PIXELS {
                continue;
            }
            for c in 0..3 {
                let mut m = crate::metrics::SignedMean::default();
                for &(x, y) in &pixels {
                    m.add(
                        actual.get_pixel(x, y)[c],
                        exact(reference[(y * w + x) as usize].to_array()[c]),
                    );
                }
                let (mean, lo, hi) = m.bounds(BIAS_ARITHMETIC);
                let tile = BiasTile {
                    x: tx,
                    y: ty,
                    mean,
                    lo,
                    hi,
                    slack: (mean - lo).min(hi - mean),
                };
                if worst.is_none_or(|t| tile.slack < t.slack) {
                    worst = Some(tile);
                }
                if largest.is_none_or(|t| tile.mean.abs() > t.mean.abs()) {
                    largest = Some(tile);
                }
            }
        }
    }
    largest.zip(worst)
}

/// Threshold comparison with position deviation and edge leeway, the largest plain
/// difference, and FLIP.
fn judge(actual: &RgbImage, expected: &RgbImage, leeway: Option<EdgeLeeway<'_>>, t: Tolerance) -> Outcome {
    let cmp = threshold_compare_at_edges(actual, expected, leeway, t.threshold, t.deviation);
    let stats = image_error_stats(actual, expected);
    let max = actual
        .pixels()
        .zip(expected.pixels())
        .map(|(a, b)| (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0))
        .max()
        .unwrap_or(0);
    let pass = cmp.failed == 0 && stats.flip_mean <= t.flip;
    Outcome {
        status: if pass { Status::Pass } else { Status::Fail },
        detail: format!(
            "max {max}/255, {} px beyond {}/255 within {} px, FLIP {:.4}",
            cmp.failed, t.threshold, t.deviation, stats.flip_mean
        ),
        images: (!pass).then(|| [expected.clone(), actual.clone(), cmp.difference]),
        time: Duration::ZERO,
        bias_margin: None,
    }
}

/// [`judge`] for a shadowed image: a pixel within the band of a shadow edge passes when each
/// channel lies between the reference's shadowed and lit colours there (± the threshold);
/// FLIP is taken with the band's expected pixels set to the actual ones.
pub fn judge_shadowed(
    actual: &RgbImage,
    expected: &RgbImage,
    leeway: EdgeLeeway<'_>,
    bands: &crate::reference::ShadowBands,
    format: OutputFormat,
    t: Tolerance,
) -> Outcome {
    let cmp = threshold_compare_at_edges(actual, expected, Some(leeway), t.threshold, t.deviation);
    let w = actual.width();
    let (mut failed, mut band_px) = (0, 0);
    let mut difference = cmp.difference.clone();
    let mut neutral = expected.clone();
    for (i, &band) in bands.band.iter().enumerate() {
        let (x, y) = (i as u32 % w, i as u32 / w);
        let a = actual.get_pixel(x, y);
        let ok = match band {
            true => {
                band_px += 1;
                neutral.put_pixel(x, y, *a);
                let (lo, hi) = (encode(bands.shadowed[i], format), encode(bands.lit[i], format));
                (0..3).all(|c| {
                    let (l, h) = (lo[c].min(hi[c]), lo[c].max(hi[c]));
                    a[c].saturating_add(t.threshold) >= l && a[c] <= h.saturating_add(t.threshold)
                })
            }
            false => *difference.get_pixel(x, y) != image::Rgb([255, 0, 0]),
        };
        if !ok {
            difference.put_pixel(x, y, image::Rgb([255, 0, 0]));
        } else if band {
            difference.put_pixel(x, y, image::Rgb([a[0] / 3, a[1] / 3, a[2] / 3]));
        }
        failed += !ok as usize;
    }
    let flip = image_error_stats(actual, &neutral).flip_mean;
    let pass = failed == 0 && flip <= t.flip;
    Outcome {
        status: if pass { Status::Pass } else { Status::Fail },
        detail: format!(
            "{failed} px beyond {}/255 within {} px; {band_px} px within {:.1} texels of a shadow edge; {} px in exact shadow; FLIP {flip:.4}",
            t.threshold, t.deviation, bands.reach, bands.in_shadow
        ),
        images: (!pass).then(|| [expected.clone(), actual.clone(), difference]),
        time: Duration::ZERO,
        bias_margin: None,
    }
}

/// Inside the outline an MSAA pixel is shaded once, at its centre: held to the exact centres.
const MSAA_INSIDE_STEPS: u32 = 2;

/// N-sample MSAA against the exact sphere box-filtered over 8 × 8 points per pixel.
/// - Inside the outline (pixels whose 3 × 3 neighbourhood the surface covers at every
///   centre), within 2/255 of the exact image at the centres: the tessellation's error.
/// - Over the image, RMSE at most 1.25/√N of what a perfect one-sample image (the exact
///   centres) scores, plus 0.001: coverage from N well-spread samples errs as 1/√N.
fn msaa(r: &mut Renderer, preset: Preset, samples: u32) -> Result<Outcome> {
    let mut s = Scene::lecture_sphere(128)?;
    s.size = (96, 96);
    s.set_preset(preset);
    s.set_silhouettes(None);
    s.samples = samples;
    s.output = OutputFormat::Float;
    let frame = r.render(&s)?;
    let got: Vec<DVec3> = frame
        .float
        .as_ref()
        .map(|f| {
            f.iter()
                .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64).clamp(DVec3::ZERO, DVec3::ONE))
                .collect()
        })
        .unwrap_or_default();
    let (Some(boxed), Some(centres)) = (exact_supersampled(&s, 8), exact_supersampled(&s, 1)) else {
        return Err(crate::Error::Internal("the sphere has no exact surface".into()));
    };
    let (w, h) = (s.size.0 as usize, s.size.1 as usize);
    let inside = |i: usize| {
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        (-1..=1).all(|dy| {
            (-1..=1).all(|dx| {
                let (u, v) = (x + dx, y + dy);
                u >= 0 && v >= 0 && u < w as i64 && v < h as i64 && boxed.covered[v as usize * w + u as usize]
            })
        })
    };
    let rmse = |a: &[DVec3], b: &[DVec3]| {
        let sum: f64 = a.iter().zip(b).map(|(x, y)| (*x - *y).length_squared()).sum();
        (sum / (3 * a.len().max(1)) as f64).sqrt()
    };
    let worst_inside = (0..w * h)
        .filter(|&i| inside(i))
        .map(|i| (got[i] - centres.color[i]).abs().max_element())
        .fold(0.0, f64::max);
    let (rmse_gpu, rmse_one) = (rmse(&got, &boxed.color), rmse(&centres.color, &boxed.color));
    let bound = 1.25 * rmse_one / (samples as f64).sqrt() + 0.001;
    let pass = got.len() == w * h && worst_inside <= MSAA_INSIDE_STEPS as f64 / 255.0 && rmse_gpu <= bound;
    let to8 = |c: &[DVec3]| crate::metrics::to_rgb8(s.size.0, s.size.1, c);
    let images = (!pass).then(|| {
        let (expected, actual) = (to8(&boxed.color), to8(&got));
        let difference = threshold_compare(&actual, &expected, 4, 1).difference;
        [expected, actual, difference]
    });
    Ok(Outcome {
        status: if pass { Status::Pass } else { Status::Fail },
        detail: format!(
            "inside max {:.1}/255, RMSE {rmse_gpu:.5} (bound {bound:.5}; one sample {rmse_one:.5})",
            255.0 * worst_inside
        ),
        images,
        time: Duration::ZERO,
        bias_margin: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_list_has_unique_names_and_every_group() {
        let c = cases();
        let mut names: Vec<&str> = c.iter().map(|c| c.name.as_str()).collect();
        let n = names.len();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n, "duplicate case names");
        assert_eq!(c.iter().filter(|c| c.name.starts_with("matrix.")).count(), 6 * 4 * 3);
        for group in ["msaa.", "output.srgb", "output.unorm", "extremes."] {
            assert!(c.iter().any(|c| c.name.starts_with(group)), "{group}");
        }
        assert!(names.contains(&"matrix.phong.torus.point.1x"));
    }
}
