//! Shared by the integration tests: a renderer with validation always on, the check that it
//! reported nothing, and the pixel comparison the mode tests share.
#![allow(dead_code)] // each test binary uses a different subset

use std::sync::Arc;

use ashade::vk::ValidationLog;
use ashade::{Renderer, RendererDesc};

/// A renderer on the device `ASHADE_DEVICE` names (an index or a name substring; the best
/// one when unset) with the validation layer on. Panics — failing the test — when there is
/// no such Vulkan device or no validation layer: a test never passes by finding nothing to
/// test.
pub fn renderer() -> Renderer {
    match Renderer::new(&RendererDesc {
        device: RendererDesc::from_env().device,
        validation: true,
    }) {
        Ok(r) => r,
        Err(e) => panic!(
            "no Vulkan renderer for the test: {e} (run `make test`, which installs lavapipe and the validation layers)"
        ),
    }
}

/// Drops the renderer, then asserts the layer sent no error and no warning, destruction
/// (leak reports) included. Fails when something made by the renderer (a `Prepared`) still
/// holds the device: its destruction, and the reports it brings, would come after the check.
pub fn assert_clean(renderer: Renderer) {
    let log: Arc<ValidationLog> = renderer.validation_log();
    let device = renderer.device_watch();
    drop(renderer);
    assert!(
        device.upgrade().is_none(),
        "the device outlives the renderer (a Prepared still alive?): drop it before assert_clean"
    );
    assert_eq!(
        (log.errors(), log.warnings()),
        (0, 0),
        "validation messages:\n{}",
        log.messages().join("\n")
    );
}

/// Pixels whose RGBA differs between two frames of one size.
pub fn differing_pixels(a: &ashade::Frame, b: &ashade::Frame) -> usize {
    a.rgba
        .chunks_exact(4)
        .zip(b.rgba.chunks_exact(4))
        .filter(|(p, q)| p != q)
        .count()
}

/// Pixels that are not black (on a black background: what a surface covers).
pub fn lit_pixels(f: &ashade::Frame) -> usize {
    f.rgba.chunks_exact(4).filter(|p| p[..3] != [0, 0, 0]).count()
}

/// round(255 clamp(c, 0, 1)), the value a UNORM attachment stores (±1 allowed by Vulkan).
pub fn unorm(c: f64) -> i32 {
    (255.0 * c.clamp(0.0, 1.0)).round() as i32
}

/// Per-pixel statistics of a comparison against the reference.
#[derive(Debug, Default)]
pub struct Compared {
    /// Surface pixels compared.
    pub checked: usize,
    /// Largest difference in 1/255 steps.
    pub worst: i32,
    /// Mean signed difference GPU − 255 × reference per channel, steps.
    pub mean: [f64; 3],
}

/// What the f32 shading may add to a mean signed difference beyond 8-bit rounding, steps
/// (the tests' share of the bound docs/conformance.md derives for `ashade conform`).
pub const MEAN_ARITHMETIC: f64 = 0.1;

/// The signed differences of one channel against exact values r = 255 c: the library's
/// [`ashade::metrics::SignedMean`], checked against the range 8-bit conversion allows widened
/// by [`MEAN_ARITHMETIC`].
#[derive(Debug, Default, Clone, Copy)]
pub struct SignedMean(ashade::metrics::SignedMean);

impl SignedMean {
    /// Adds a stored 8-bit value against exact `c` in [0, 1].
    pub fn add(&mut self, stored: u8, c: f64) {
        self.0.add(stored, 255.0 * c.clamp(0.0, 1.0));
    }

    /// The mean; panics, naming `what`, when it lies outside what rounding allows widened by
    /// [`MEAN_ARITHMETIC`].
    pub fn check(&self, what: &str) -> f64 {
        let (mean, lo, hi) = self.0.bounds(MEAN_ARITHMETIC);
        assert!(
            (lo..=hi).contains(&mean),
            "{what}: mean signed difference {mean:+.3}/255 over {} pixels outside [{lo:+.3}, {hi:+.3}]",
            self.0.len()
        );
        mean
    }
}

/// Compares `frame` with the reference at every `step`-th pixel centre that the reference
/// sees on a surface. With `stable_faces`, only pixels whose neighbours one pixel away hit the
/// same triangle count (face shading is discontinuous across edges, where a rasteriser may
/// pick either side); otherwise only pixels whose neighbours hit the same object (no
/// silhouette edge nearby). Panics past `tolerance` steps of 1/255, or where a channel's mean
/// signed difference, over the image or over a block of it, lies outside what 8-bit rounding
/// allows (see [`SignedMean`]).
pub fn compare_with_reference(
    scene: &ashade::Scene,
    frame: &ashade::Frame,
    step: usize,
    tolerance: i32,
    stable_faces: bool,
) -> Compared {
    use ashade::reference::{shade_hit, trace_pixel};
    let mut out = Compared::default();
    let mut means = Means::default();
    let (w, h) = scene.size;
    for y in (1..h - 1).step_by(step) {
        for x in (1..w - 1).step_by(step) {
            let Some((k, hit)) = trace_pixel(scene, x, y) else {
                continue;
            };
            let same = |dx: i32, dy: i32| {
                let n = trace_pixel(scene, (x as i32 + dx) as u32, (y as i32 + dy) as u32);
                n.is_some_and(|(k2, h2)| k2 == k && (!stable_faces || h2.triangle == hit.triangle))
            };
            if !(same(-1, 0) && same(1, 0) && same(0, -1) && same(0, 1)) {
                continue;
            }
            let want = shade_hit(scene, &scene.objects[k], &hit);
            let got = frame.pixel(x, y);
            for c in 0..3 {
                means.add(x, y, c, got[c], want[c]);
                let d = (got[c] as i32 - unorm(want[c])).abs();
                out.worst = out.worst.max(d);
                assert!(
                    d <= tolerance,
                    "pixel ({x},{y}) channel {c}: GPU {} reference {:.2} (tolerance {tolerance})",
                    got[c],
                    255.0 * want[c]
                );
            }
            out.checked += 1;
        }
    }
    out.mean = means.check("the reference");
    out
}

/// The side of the square blocks [`Means`] bounds the mean over, pixels.
const MEAN_BLOCK: u32 = 24;
/// Samples a block needs for its mean to be bounded.
const MEAN_MIN_PIXELS: usize = 24;

/// The signed means of a comparison per channel, over the image and per block of
/// [`MEAN_BLOCK`] pixels: a defect confined to a highlight moves too few pixels to show in
/// the image's mean.
#[derive(Default)]
pub struct Means {
    image: [SignedMean; 3],
    blocks: std::collections::BTreeMap<(u32, u32), [SignedMean; 3]>,
}

impl Means {
    /// Adds pixel (x, y)'s stored channel `c` against exact `value`.
    pub fn add(&mut self, x: u32, y: u32, c: usize, stored: u8, value: f64) {
        self.image[c].add(stored, value);
        let block = self.blocks.entry((x / MEAN_BLOCK, y / MEAN_BLOCK)).or_default();
        block[c].add(stored, value);
    }

    /// The image's mean per channel; panics, naming `what` and the block, where the image's
    /// or a block's lies outside what rounding allows.
    pub fn check(&self, what: &str) -> [f64; 3] {
        for ((bx, by), block) in &self.blocks {
            for (c, m) in block.iter().enumerate().filter(|(_, m)| m.0.len() >= MEAN_MIN_PIXELS) {
                let (x, y) = (bx * MEAN_BLOCK, by * MEAN_BLOCK);
                m.check(&format!(
                    "{what}, channel {c}, the {MEAN_BLOCK}-pixel block at ({x}, {y})"
                ));
            }
        }
        [0, 1, 2].map(|c| self.image[c].check(&format!("{what}, channel {c}")))
    }
}

/// [`assert_matches`] against the reference rasteriser's image, and the signed [`Means`] of
/// its interior: pixels covered, with their four neighbours covered, within `threshold`.
pub fn assert_matches_reference(
    name: &str,
    actual: &image::RgbImage,
    reference: &ashade::reference::RefImage,
    threshold: u8,
    deviation: u32,
    flip_limit: f64,
) -> [f64; 3] {
    let expected = reference.to_rgb8();
    assert_matches(name, actual, &expected, threshold, deviation, flip_limit);
    let (w, h) = actual.dimensions();
    let covered = |x: u32, y: u32| reference.covered[(y * w + x) as usize];
    let mut means = Means::default();
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let (a, e) = (actual.get_pixel(x, y), expected.get_pixel(x, y));
            let inside =
                covered(x, y) && covered(x - 1, y) && covered(x + 1, y) && covered(x, y - 1) && covered(x, y + 1);
            if inside && (0..3).all(|c| a[c].abs_diff(e[c]) <= threshold) {
                let value = reference.color[(y * w + x) as usize].to_array();
                (0..3).for_each(|c| means.add(x, y, c, a[c], value[c]));
            }
        }
    }
    let mean = means.check(name);
    println!("{name}: mean signed difference {mean:+.3?}/255 over the interior");
    mean
}

/// Writes `<name>-expected.png`, `-actual.png` and `-difference.png` under the target
/// folder's test scratch space and returns a line naming them, for a failure message.
pub fn write_failure(
    name: &str,
    expected: &image::RgbImage,
    actual: &image::RgbImage,
    difference: &image::RgbImage,
) -> String {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("failures");
    let _ = std::fs::create_dir_all(&dir);
    let mut paths = Vec::new();
    for (suffix, img) in [("expected", expected), ("actual", actual), ("difference", difference)] {
        let p = dir.join(format!("{name}-{suffix}.png"));
        let _ = ashade::Frame::from_rgb8(img).save_png(&p);
        paths.push(p.display().to_string());
    }
    format!("images: {}", paths.join(" "))
}

/// Compares a GPU frame with an expected 8-bit image the VK-GL-CTS way and prints the
/// figures; on failure writes the images and panics with their paths.
pub fn assert_matches(
    name: &str,
    actual: &image::RgbImage,
    expected: &image::RgbImage,
    threshold: u8,
    deviation: u32,
    flip_limit: f64,
) -> ashade::metrics::ErrorStats {
    assert_matches_allowing(name, actual, expected, threshold, deviation, flip_limit, 0)
}

/// [`assert_matches`] letting `allowed` pixels fail the threshold comparison.
pub fn assert_matches_allowing(
    name: &str,
    actual: &image::RgbImage,
    expected: &image::RgbImage,
    threshold: u8,
    deviation: u32,
    flip_limit: f64,
    allowed: usize,
) -> ashade::metrics::ErrorStats {
    use ashade::metrics::{error_stats, threshold_compare, to_linear};
    let (w, h) = actual.dimensions();
    let stats = error_stats(w, h, &to_linear(actual), &to_linear(expected), None);
    let t = threshold_compare(actual, expected, threshold, deviation);
    println!(
        "{name}: {stats}; {} pixels past {threshold}/255 within {deviation} px",
        t.failed
    );
    if t.failed > allowed || stats.flip_mean > flip_limit {
        let where_ = write_failure(name, expected, actual, &t.difference);
        panic!("{name}: {} pixels past {threshold}/255 within {deviation} px, FLIP mean {:.5} (limit {flip_limit}); {where_}", t.failed, stats.flip_mean);
    }
    stats
}

/// The first bytes of a PNG whose header claims `width` × `height` (valid signature, IHDR and
/// CRC; no image data).
pub fn png_header(width: u32, height: u32) -> Vec<u8> {
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    let crc = crc32(&ihdr);
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    out.extend_from_slice(&13u32.to_be_bytes());
    out.extend_from_slice(&ihdr);
    out.extend_from_slice(&crc.to_be_bytes());
    out
}

/// CRC-32 as PNG chunks use it.
pub fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// The two lights the mode tests sweep: the canonical distant light toward normalize(1, 1, 1),
/// and a point light of the same colour at `point`.
pub fn both_lights(point: glam::DVec3) -> [(&'static str, ashade::scene::Light); 2] {
    use ashade::scene::Light;
    [
        (
            "directional",
            Light::Directional {
                direction: glam::DVec3::ONE.normalize(),
                color: [0.8; 3],
            },
        ),
        (
            "point",
            Light::Point {
                position: point,
                color: [0.8; 3],
                falloff: ashade::scene::Falloff::None,
            },
        ),
    ]
}
