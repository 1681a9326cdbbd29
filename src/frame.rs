//! A rendered frame in host memory, and writing it as a PNG that appears whole or not at all.

use std::path::Path;
use std::time::Duration;

use crate::{Error, Result};

/// A rendered frame in host memory: RGBA8, row 0 at the top.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, rows top to bottom.
    pub rgba: Vec<u8>,
    /// Submit-to-fence wall time of the frame.
    pub gpu_wall: Duration,
    /// Device time of the frame from GPU timestamps, where the queue supports them.
    pub gpu_time: Option<Duration>,
    /// Whether a surface covers each pixel (depth above the cleared 0), when the frame was
    /// drawn with [`DrawOptions::coverage`].
    pub covered: Option<Vec<bool>>,
    /// The raw RGBA values, for scenes with [`Scene::float_output`] (`rgba` then holds them
    /// clamped and rounded to 8 bits).
    pub float: Option<Vec<[f32; 4]>>,
}

impl Frame {
    /// The pixel at (x, y), (0, 0) top-left.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = 4 * (y as usize * self.width as usize + x as usize);
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }

    /// A frame holding an 8-bit RGB image (to save it the same way).
    pub fn from_rgb8(img: &image::RgbImage) -> Frame {
        let rgba = img.pixels().flat_map(|p| [p[0], p[1], p[2], 255]).collect();
        Frame {
            width: img.width(),
            height: img.height(),
            rgba,
            gpu_wall: Duration::ZERO,
            gpu_time: None,
            covered: None,
            float: None,
        }
    }

    /// The frame as an 8-bit RGB image.
    pub fn to_rgb8(&self) -> image::RgbImage {
        let rgb = self.rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        image::RgbImage::from_raw(self.width, self.height, rgb).unwrap_or_default()
    }

    /// Writes the frame as an RGB PNG. The file appears complete or not at all: it is written
    /// to a temporary file in the same folder and renamed over `path`.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let rgb = self.to_rgb8();
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let io = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut builder = tempfile::Builder::new();
        // tempfile creates 0600 files; an output image is an ordinary file (0644 before umask).
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644));
        let mut tmp = builder
            .prefix(".ashade-")
            .suffix(".png.part")
            .tempfile_in(folder)
            .map_err(io)?;
        {
            use image::ImageEncoder;
            let writer = std::io::BufWriter::new(tmp.as_file_mut());
            image::codecs::png::PngEncoder::new_with_quality(
                writer,
                image::codecs::png::CompressionType::Fast,
                image::codecs::png::FilterType::Adaptive,
            )
            .write_image(&rgb, self.width, self.height, image::ExtendedColorType::Rgb8)
            .map_err(|e| Error::Image {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        }
        tmp.as_file().sync_all().map_err(io)?;
        tmp.persist(path).map_err(|e| io(e.error))?;
        Ok(())
    }
}
