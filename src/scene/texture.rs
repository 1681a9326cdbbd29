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
        })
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
                })
            })
            .clone()
    }

    /// The texel at integer coordinates, wrapped (repeat addressing).
    pub fn texel(&self, x: i64, y: i64) -> [u8; 4] {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x, y) = (x.rem_euclid(w) as usize, y.rem_euclid(h) as usize);
        let i = 4 * (y * self.width as usize + x);
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }
}
