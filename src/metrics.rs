//! Image error metrics: statistics, the VK-GL-CTS style threshold-with-position-deviation
//! comparison, and FLIP.
//!
//! All work on 8-bit RGB images or f64 linear colour in [0, 1]. FLIP (NVIDIA's perceptual
//! metric, through `nv-flip`) takes the 8-bit values as the sRGB-encoded image a viewer
//! would display, which is how the PNGs ashade writes are shown.

use glam::DVec3;
use image::RgbImage;

/// Error of `actual` against `expected`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Largest per-channel absolute difference, in [0, 1].
    pub max: f64,
    /// Root mean square over channels of the compared pixels, in [0, 1].
    pub rmse: f64,
    /// 20 log10(1 / rmse) in dB (infinite when identical).
    pub psnr: f64,
    /// Mean FLIP error over the whole image, in [0, 1].
    pub flip_mean: f64,
    /// Pixels compared (covered in both, or every pixel when no coverage is given).
    pub both: usize,
    /// Pixels covered only in `actual`.
    pub only_actual: usize,
    /// Pixels covered only in `expected`.
    pub only_expected: usize,
}

impl std::fmt::Display for ErrorStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "max {:.4} ({:.1}/255), RMSE {:.5}, PSNR {:.2} dB, FLIP mean {:.5}, {} pixels compared",
            self.max,
            self.max * 255.0,
            self.rmse,
            self.psnr,
            self.flip_mean,
            self.both
        )?;
        if self.only_actual + self.only_expected > 0 {
            write!(
                f,
                " ({} covered only in actual, {} only in expected)",
                self.only_actual, self.only_expected
            )?;
        }
        Ok(())
    }
}

/// 8-bit image → linear colour per pixel.
pub fn to_linear(img: &RgbImage) -> Vec<DVec3> {
    img.pixels()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) / 255.0)
        .collect()
}

/// One channel as a UNORM attachment stores it: round(255 clamp(v, 0, 1)).
pub fn unorm8(v: f64) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// The sRGB transfer function of IEC 61966-2-1: linear [0, 1] (clamped) to encoded [0, 1].
pub fn srgb_encode(c: f64) -> f64 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse of [`srgb_encode`]: encoded [0, 1] to linear.
pub fn srgb_decode(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The RGB bytes of RGBA pixels (alpha dropped).
pub fn rgba_to_rgb(rgba: &[u8]) -> Vec<u8> {
    rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect()
}

/// Linear colour → 8-bit image, [`unorm8`] per channel.
pub fn to_rgb8(width: u32, height: u32, color: &[DVec3]) -> RgbImage {
    let data = color.iter().flat_map(|c| c.to_array().map(unorm8)).collect();
    RgbImage::from_raw(width, height, data).unwrap_or_else(|| RgbImage::new(width, height))
}

/// The mean signed difference of stored 8-bit values against exact ones r = 255 c (in
/// steps), and the range conversion to 8 bits allows it: Vulkan returns either integer nearest
/// r (r itself where it is one), so each value errs by −frac(r) or 1 − frac(r), and a mean lies
/// in [−mean frac, mean (1 − frac)] (docs/conformance.md). `ashade conform` bounds it per
/// tile, the tests per block and image, each widened by its own share for the arithmetic.
#[derive(Clone, Copy, Debug, Default)]
pub struct SignedMean {
    sum: f64,
    down: f64,
    up: f64,
    n: usize,
}

impl SignedMean {
    /// Adds a stored value against its exact value `r`, in steps (255 c, after any encoding).
    pub fn add(&mut self, stored: u8, r: f64) {
        let f = r - r.floor();
        self.sum += stored as f64 - r;
        if f > 0.0 {
            (self.down, self.up) = (self.down + f, self.up + 1.0 - f);
        }
        self.n += 1;
    }

    /// Values added.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether none was added.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The mean and the bounds rounding allows it, widened by `arithmetic` steps each way.
    pub fn bounds(&self, arithmetic: f64) -> (f64, f64, f64) {
        let n = self.n.max(1) as f64;
        (self.sum / n, -self.down / n - arithmetic, self.up / n + arithmetic)
    }
}

/// The RMSE that rounding to 8 bits alone gives: a uniform error of ±1/2 step.
pub const EIGHT_BIT_FLOOR: f64 = 1.0 / (255.0 * 3.464_101_615_137_754_6);

/// Statistics of `actual` against `expected` (same size). With coverage masks, max/RMSE/PSNR
/// are taken over the pixels both cover and the pixels one covers alone are counted; FLIP is
/// always over the whole 8-bit images.
pub fn error_stats(
    width: u32,
    height: u32,
    actual: &[DVec3],
    expected: &[DVec3],
    coverage: Option<(&[bool], &[bool])>,
) -> ErrorStats {
    let mut s = ErrorStats::default();
    let mut sum = 0.0;
    for i in 0..actual.len().min(expected.len()) {
        if let Some((ca, ce)) = coverage {
            match (ca[i], ce[i]) {
                (true, true) => {}
                (true, false) => {
                    s.only_actual += 1;
                    continue;
                }
                (false, true) => {
                    s.only_expected += 1;
                    continue;
                }
                (false, false) => continue,
            }
        }
        let d = (actual[i] - expected[i]).abs();
        s.max = s.max.max(d.max_element());
        sum += d.length_squared();
        s.both += 1;
    }
    s.rmse = if s.both > 0 {
        (sum / (3 * s.both) as f64).sqrt()
    } else {
        0.0
    };
    s.psnr = if s.rmse > 0.0 {
        20.0 * (1.0 / s.rmse).log10()
    } else {
        f64::INFINITY
    };
    s.flip_mean = flip_mean(&to_rgb8(width, height, actual), &to_rgb8(width, height, expected));
    s
}

/// [`error_stats`] of two 8-bit images of one size, over every pixel: what `ashade compare`
/// prints.
pub fn image_error_stats(actual: &RgbImage, expected: &RgbImage) -> ErrorStats {
    let (w, h) = actual.dimensions();
    error_stats(w, h, &to_linear(actual), &to_linear(expected), None)
}

/// Mean FLIP error of `test` against `reference` (same size), at the default viewing
/// distance (67 pixels per degree).
pub fn flip_mean(test: &RgbImage, reference: &RgbImage) -> f64 {
    let (w, h) = reference.dimensions();
    let r = nv_flip::FlipImageRgb8::with_data(w, h, reference.as_raw());
    let t = nv_flip::FlipImageRgb8::with_data(w, h, test.as_raw());
    let err = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    nv_flip::FlipPool::from_image(&err).mean() as f64
}

/// The outcome of [`threshold_compare`].
#[derive(Clone, Debug)]
pub struct ThresholdResult {
    /// Pixels that failed.
    pub failed: usize,
    /// Failed pixels in red over a dimmed copy of `actual`.
    pub difference: RgbImage,
}

/// VK-GL-CTS's threshold comparison with position deviation, both ways: a pixel of `actual`
/// passes when some pixel of `expected` within `deviation` pixels (Chebyshev) is within
/// `threshold` in every channel, and likewise each pixel of `expected` must find a match in
/// `actual` — so a feature missing from either image fails. The deviation absorbs edges that
/// fall on the other side of a pixel centre; the threshold absorbs rounding.
pub fn threshold_compare(actual: &RgbImage, expected: &RgbImage, threshold: u8, deviation: u32) -> ThresholdResult {
    threshold_compare_at_edges(actual, expected, None, threshold, deviation)
}

/// Where a device's rasteriser may legitimately differ from the reference at edges
/// (`reference::rasterize_with_margin`): per pixel, the 8-bit colours it may show where an
/// edge within the sub-pixel margin puts it in doubt; empty where nothing is.
pub struct EdgeLeeway<'a> {
    /// Per pixel, row by row.
    pub alternatives: &'a [Vec<[u8; 3]>],
}

/// [`threshold_compare`], with edge leeway. An actual pixel also passes when it matches one
/// of its pixel's alternatives (a centre the device's snapped edges assign to another
/// triangle or to the background). An expected pixel in doubt need not be found in `actual`:
/// the actual pixel there is still checked, against its neighbours or the alternatives.
pub fn threshold_compare_at_edges(
    actual: &RgbImage,
    expected: &RgbImage,
    leeway: Option<EdgeLeeway<'_>>,
    threshold: u8,
    deviation: u32,
) -> ThresholdResult {
    let (w, h) = actual.dimensions();
    let d = deviation as i64;
    let close = |a: &image::Rgb<u8>, b: &image::Rgb<u8>| (0..3).all(|c| a[c].abs_diff(b[c]) <= threshold);
    let matched = |img: &RgbImage, other: &RgbImage, x: u32, y: u32| {
        let p = img.get_pixel(x, y);
        (-d..=d).any(|dy| {
            (-d..=d).any(|dx| {
                let (qx, qy) = (x as i64 + dx, y as i64 + dy);
                qx >= 0 && qy >= 0 && qx < w as i64 && qy < h as i64 && close(p, other.get_pixel(qx as u32, qy as u32))
            })
        })
    };
    let mut failed = 0;
    let mut difference = RgbImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let i = y as usize * w as usize + x as usize;
            let doubt: &[[u8; 3]] = leeway.as_ref().map_or(&[], |l| &l.alternatives[i]);
            let alternative = doubt.iter().any(|c| close(actual.get_pixel(x, y), &image::Rgb(*c)));
            let ok = (matched(actual, expected, x, y) || alternative)
                && (!doubt.is_empty() || matched(expected, actual, x, y));
            let a = actual.get_pixel(x, y);
            difference.put_pixel(
                x,
                y,
                if ok {
                    image::Rgb([a[0] / 3, a[1] / 3, a[2] / 3])
                } else {
                    image::Rgb([255, 0, 0])
                },
            );
            failed += !ok as usize;
        }
    }
    ThresholdResult { failed, difference }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{frame_error, RefImage};

    /// The bias bound, worked by hand: exact 127.25 stored as 127 and 128 (−0.25, +0.75),
    /// and exact 10 stored as 10 (no rounding): mean 0.5 / 3, bounds −0.5 / 3 and 1.5 / 3.
    #[test]
    fn a_signed_mean_and_its_rounding_bounds() {
        let mut m = SignedMean::default();
        for (stored, r) in [(127, 127.25), (128, 127.25), (10, 10.0)] {
            m.add(stored, r);
        }
        let (mean, lo, hi) = m.bounds(0.1);
        assert_eq!(m.len(), 3);
        assert!((mean - 0.5 / 3.0).abs() < 1e-12, "{mean}");
        assert!((lo - (-0.5 / 3.0 - 0.1)).abs() < 1e-12, "{lo}");
        assert!((hi - (1.5 / 3.0 + 0.1)).abs() < 1e-12, "{hi}");
    }

    /// The figures the bench and the budget report, against values worked out by hand.
    #[test]
    fn error_figures_of_a_known_difference() {
        let grey = DVec3::splat(0.5);
        // One pixel 0.3 off in red alone; the others equal.
        let actual = [grey, DVec3::new(0.8, 0.5, 0.5), DVec3::ZERO, DVec3::ONE];
        let expected = [grey, grey, DVec3::ZERO, DVec3::ONE];
        let s = error_stats(2, 2, &actual, &expected, None);
        let rmse = (0.09f64 / 12.0).sqrt(); // 0.3² over 4 pixels × 3 channels
        assert!((s.max - 0.3).abs() < 1e-12 && (s.rmse - rmse).abs() < 1e-12, "{s:?}");
        assert!((s.psnr - 20.0 * (1.0 / rmse).log10()).abs() < 1e-9);
        assert_eq!((s.both, s.only_actual, s.only_expected), (4, 0, 0));
        // Coverage: pixel 2 in `actual` alone, pixel 3 in `expected` alone.
        let (ca, ce) = ([true, true, true, false], [true, true, false, true]);
        let s = error_stats(2, 2, &actual, &expected, Some((&ca, &ce)));
        assert_eq!((s.both, s.only_actual, s.only_expected), (2, 1, 1));
        assert!((s.rmse - (0.09f64 / 6.0).sqrt()).abs() < 1e-12, "{s:?}");

        // A frame of 8-bit 128 against exact 0.5 everywhere: 0.5/255 off in every channel.
        let frame = crate::Frame::from_rgb8(&RgbImage::from_pixel(3, 2, image::Rgb([128; 3])));
        let half = RefImage {
            width: 3,
            height: 2,
            color: vec![grey; 6],
            covered: vec![true; 6],
        };
        let (all, shading) = frame_error(&frame, &half, &half);
        assert!((all.rmse - 0.5 / 255.0).abs() < 1e-12, "{all:?}");
        assert!(shading.is_none(), "a frame without coverage has no shading figure");
    }
}
