//! Textures on the CPU: loading with limits, and the built-in checker.
//!
//! Texel values are used as they are stored (UNORM, no sRGB decode), as the lecture's
//! OpenGL example does with a plain RGB texture, unless the texture is marked sRGB (glTF's
//! base colour): then the sampler decodes it.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use crate::{Error, Result};

/// Largest texture side accepted at load time (the renderer checks the device's own limit).
pub const MAX_TEXTURE_SIDE: u32 = 16384;
/// Largest decoded texture, in bytes.
pub const MAX_TEXTURE_BYTES: u64 = 512 << 20;

/// An RGBA8 texture.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Where it came from, for messages.
    pub name: String,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width * height * 4` bytes, row 0 at v = 0.
    pub rgba: Vec<u8>,
    /// Whether the colour channels are sRGB-encoded (decoded when sampled).
    pub srgb: bool,
    /// How it is addressed and filtered.
    pub sampling: Sampling,
}

/// How texture coordinates outside [0, 1) address a texture, per axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// The texture tiles.
    #[default]
    Repeat,
    /// The edge texels extend.
    ClampToEdge,
    /// The texture tiles, every other copy mirrored.
    MirroredRepeat,
}

/// A texture's sampler: addressing, filters and mipmaps. The default is the lecture's
/// `texture()` on an unmipmapped GL_LINEAR, GL_REPEAT texture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Sampling {
    /// Addressing along u and v.
    pub wrap: [Wrap; 2],
    /// Magnification by the nearest texel instead of bilinear.
    pub nearest_mag: bool,
    /// Minification by the nearest texel (of the chosen level) instead of bilinear.
    pub nearest_min: bool,
    /// A mip chain (box-filtered on load), and how levels are chosen: `Some(true)` blends the
    /// two nearest levels, `Some(false)` takes the nearest; `None`: level 0 only.
    pub mipmaps: Option<bool>,
}

impl Texture {
    /// Decodes an image file, refusing anything over [`MAX_TEXTURE_SIDE`] or
    /// [`MAX_TEXTURE_BYTES`] before allocating for it.
    pub fn load(path: &Path) -> Result<Texture> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Texture::decode(&bytes, &path.display().to_string())
    }

    /// Decodes an image (PNG or JPEG) from memory, with the limits of [`Texture::load`];
    /// `name` names it in messages.
    pub fn decode(bytes: &[u8], name: &str) -> Result<Texture> {
        let err = |message: String| Error::Image {
            path: name.into(),
            message,
        };
        let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| err(format!("cannot read texture: {e}")))?;
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_TEXTURE_SIDE);
        limits.max_image_height = Some(MAX_TEXTURE_SIDE);
        limits.max_alloc = Some(MAX_TEXTURE_BYTES);
        reader.limits(limits);
        let img = reader
            .decode()
            .map_err(|e| err(format!("cannot decode texture: {e}")))?;
        let rgba = img.to_rgba8();
        let (width, height) = rgba.dimensions();
        if width == 0 || height == 0 {
            return Err(err("texture has no texels".into()));
        }
        Ok(Texture {
            name: name.to_string(),
            width,
            height,
            rgba: rgba.into_raw(),
            srgb: false,
            sampling: Sampling::default(),
        })
    }

    /// One white texel, sRGB-marked or linear: what a material map the file does not give
    /// reads (1 in every channel, so its factor alone applies). Shared, so uploaded once.
    pub fn white(srgb: bool) -> Arc<Texture> {
        static WHITE: OnceLock<[Arc<Texture>; 2]> = OnceLock::new();
        let [linear, encoded] = WHITE.get_or_init(|| {
            [false, true].map(|srgb| {
                Arc::new(Texture {
                    name: "white".into(),
                    width: 1,
                    height: 1,
                    rgba: vec![255; 4],
                    srgb,
                    sampling: Sampling::default(),
                })
            })
        });
        if srgb { encoded } else { linear }.clone()
    }

    /// The built-in fallback: 256×256 texels, 8×8 squares of white and mid grey.
    pub fn checker() -> Arc<Texture> {
        static CHECKER: OnceLock<Arc<Texture>> = OnceLock::new();
        CHECKER
            .get_or_init(|| {
                let (size, squares) = (256u32, 8u32);
                let cell = size / squares;
                let rgba = (0..size * size)
                    .flat_map(|i| {
                        let (x, y) = (i % size, i / size);
                        let v = if ((x / cell) + (y / cell)) % 2 == 0 { 255 } else { 128 };
                        [v, v, v, 255]
                    })
                    .collect();
                Arc::new(Texture {
                    name: "built-in checker".into(),
                    width: size,
                    height: size,
                    rgba,
                    srgb: false,
                    sampling: Sampling::default(),
                })
            })
            .clone()
    }

    /// The texel at integer coordinates, wrapped (repeat addressing).
    pub fn texel(&self, x: i64, y: i64) -> [u8; 4] {
        let (w, h) = (self.width as i64, self.height as i64);
        let address = |i: i64, n: i64, wrap: Wrap| match wrap {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::ClampToEdge => i.clamp(0, n - 1),
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                if m < n {
                    m
                } else {
                    2 * n - 1 - m
                }
            }
        };
        let [wu, wv] = self.sampling.wrap;
        let (x, y) = (address(x, w, wu) as usize, address(y, h, wv) as usize);
        let i = 4 * (y * self.width as usize + x);
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }
}

impl Texture {
    /// The mip chain below level 0, each level half the one above (rounded down, at least 1)
    /// and each texel the mean of the 2×2 above it (edge texels repeated), colour averaged in
    /// linear light for an sRGB texture: (width, height, RGBA8) per level down to 1×1.
    pub fn mip_chain(&self) -> Vec<(u32, u32, Vec<u8>)> {
        let decode = |c: u8| match self.srgb {
            true => crate::metrics::srgb_decode(c as f64 / 255.0),
            false => c as f64 / 255.0,
        };
        let encode = |v: f64| {
            let v = if self.srgb { crate::metrics::srgb_encode(v) } else { v };
            (v * 255.0).round().clamp(0.0, 255.0) as u8
        };
        let mut out: Vec<(u32, u32, Vec<u8>)> = Vec::new();
        let (mut w, mut h) = (self.width, self.height);
        while w > 1 || h > 1 {
            let (above, aw, ah) = match out.last() {
                Some((aw, ah, t)) => (t.as_slice(), *aw, *ah),
                None => (self.rgba.as_slice(), self.width, self.height),
            };
            (w, h) = ((w / 2).max(1), (h / 2).max(1));
            let mut level = Vec::with_capacity((w * h * 4) as usize);
            for y in 0..h {
                for x in 0..w {
                    let at = |dx: u32, dy: u32| {
                        let (sx, sy) = ((2 * x + dx).min(aw - 1), (2 * y + dy).min(ah - 1));
                        4 * (sy * aw + sx) as usize
                    };
                    let corners = [at(0, 0), at(1, 0), at(0, 1), at(1, 1)];
                    for c in 0..4 {
                        let mean = corners
                            .iter()
                            .map(|&i| {
                                if c < 3 {
                                    decode(above[i + c])
                                } else {
                                    above[i + c] as f64 / 255.0
                                }
                            })
                            .sum::<f64>()
                            / 4.0;
                        level.push(if c < 3 {
                            encode(mean)
                        } else {
                            (mean * 255.0).round() as u8
                        });
                    }
                }
            }
            out.push((w, h, level));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checker_mips_down_to_its_mean_in_linear_light() {
        let rgba = (0..16)
            .flat_map(|i| {
                if (i % 4 + i / 4) % 2 == 0 {
                    [255; 4]
                } else {
                    [0, 0, 0, 255]
                }
            })
            .collect();
        let mut t = Texture {
            name: "checker".into(),
            width: 4,
            height: 4,
            rgba,
            srgb: false,
            sampling: Sampling::default(),
        };
        let chain = t.mip_chain();
        assert_eq!(chain.iter().map(|l| (l.0, l.1)).collect::<Vec<_>>(), [(2, 2), (1, 1)]);
        assert_eq!(chain[1].2, [128, 128, 128, 255]);
        // sRGB: half the light is 188 encoded, not 128.
        t.srgb = true;
        assert_eq!(t.mip_chain()[1].2, [188, 188, 188, 255]);
    }
}
