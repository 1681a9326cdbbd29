//! A rendered frame in host memory, and writing it as a PNG that appears whole or not at all.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::{Error, Result};

named! {
    /// How hard the PNG encoder works: a trade of encode time against file size (the table in
    /// docs/bench/README.md, from `ashade-lab png`, gives both).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum PngCompression {
        /// fdeflate's fast DEFLATE with the `Up` filter: several times quicker than `default`, for
        /// a somewhat larger file. The default.
        Fast = "fast",
        /// zlib-style balanced DEFLATE with adaptive filtering (the encoder's own default).
        Default = "default",
        /// The strongest DEFLATE level, adaptive filtering: smallest file, slowest.
        Best = "best",
    }
}

// `named!` takes doc comments alone on its variants, so no `#[default]` there.
#[allow(clippy::derivable_impls)]
impl Default for PngCompression {
    fn default() -> PngCompression {
        PngCompression::Fast
    }
}

impl PngCompression {
    /// Every setting, fastest first.
    pub const ALL: [PngCompression; 3] = [PngCompression::Fast, PngCompression::Default, PngCompression::Best];

    /// The name `--png-compression` takes.
    pub fn name(self) -> String {
        crate::shading::name_of(&self)
    }

    /// The `image` PNG encoder settings this compression stands for.
    pub fn encoder_settings(self) -> (image::codecs::png::CompressionType, image::codecs::png::FilterType) {
        use image::codecs::png::{CompressionType as C, FilterType as F};
        match self {
            PngCompression::Fast => (C::Fast, F::Up),
            PngCompression::Default => (C::Default, F::Adaptive),
            PngCompression::Best => (C::Best, F::Adaptive),
        }
    }
}

/// How long writing a PNG took, by stage.
#[derive(Clone, Copy, Debug, Default)]
pub struct PngTimes {
    /// Converting and compressing into memory.
    pub encode: Duration,
    /// Writing the bytes to a temporary file, syncing it and renaming it into place.
    pub write: Duration,
    /// Bytes written.
    pub bytes: usize,
}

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
    /// drawn with [`crate::DrawOptions::coverage`].
    pub covered: Option<Vec<bool>>,
    /// The depth attachment as stored (reversed-Z: 1 at the near plane, 0 where nothing was
    /// drawn), when the frame was drawn with [`crate::DrawOptions::depth`];
    /// [`Frame::view_depth`] turns it into distances.
    pub depth_ndc: Option<Vec<f32>>,
    /// The raw RGBA values, for scenes with [`crate::scene::OutputFormat::Float`] (`rgba` then holds them
    /// clamped and rounded to 8 bits).
    pub float: Option<Vec<[f32; 4]>>,
    /// The normal pass, when drawn with [`crate::DrawOptions::normal`]: per pixel the shading
    /// normal in world space (x, y, z, unit length), (0, 0, 0) where nothing is drawn.
    pub normal: Option<Vec<f32>>,
    /// The id pass, when drawn with [`crate::DrawOptions::id`]: per pixel the index in the
    /// scene of the object drawn there, `u32::MAX` where none is.
    pub ids: Option<Vec<u32>>,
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
            depth_ndc: None,
            float: None,
            normal: None,
            ids: None,
        }
    }

    /// The depth pass: each pixel's distance in front of `camera` along its view axis (the
    /// camera the frame was drawn with), +inf where nothing was drawn; `None` unless drawn
    /// with [`crate::DrawOptions::depth`].
    pub fn view_depth(&self, camera: &crate::scene::Camera) -> Option<Vec<f32>> {
        let mut depth = self.depth_ndc.clone()?;
        depth.iter_mut().for_each(|z| *z = camera.view_depth(*z as f64) as f32);
        Some(depth)
    }

    /// [`Frame::view_depth`] converted in place of [`Frame::depth_ndc`], which it takes: no
    /// copy beyond the readback's.
    pub fn take_view_depth(&mut self, camera: &crate::scene::Camera) -> Option<Vec<f32>> {
        let mut depth = self.depth_ndc.take()?;
        depth.iter_mut().for_each(|z| *z = camera.view_depth(*z as f64) as f32);
        Some(depth)
    }

    /// The depth pass as the distance from the eye along each pixel's ray through its centre
    /// (`depth-ray`): the view-axis depth over the cosine of the ray's angle to the view axis;
    /// an orthographic camera's rays are the axis, so there it is the view depth.
    pub fn ray_depth(&self, camera: &crate::scene::Camera) -> Option<Vec<f32>> {
        let mut depth = self.view_depth(camera)?;
        if camera.ortho.is_none() {
            let (w, h) = (self.width, self.height);
            let forward = -camera.basis().2;
            for (i, d) in depth.iter_mut().enumerate() {
                let (x, y) = ((i as u32 % w) as f64 + 0.5, (i as u32 / w) as f64 + 0.5);
                *d = (*d as f64 / camera.ray_direction(x, y, w, h).dot(forward)) as f32;
            }
        }
        Some(depth)
    }

    /// The frame as an 8-bit RGB image.
    pub fn to_rgb8(&self) -> image::RgbImage {
        let rgb = crate::metrics::rgba_to_rgb(&self.rgba);
        image::RgbImage::from_raw(self.width, self.height, rgb).unwrap_or_default()
    }

    /// The frame as RGB PNG bytes, compressed as `compression` says.
    pub fn encode_png(&self, compression: PngCompression) -> std::result::Result<Vec<u8>, image::ImageError> {
        use image::ImageEncoder;
        let rgb = self.to_rgb8();
        let mut bytes = Vec::with_capacity(rgb.len() / 4);
        let (c, f) = compression.encoder_settings();
        image::codecs::png::PngEncoder::new_with_quality(&mut bytes, c, f).write_image(
            &rgb,
            self.width,
            self.height,
            image::ExtendedColorType::Rgb8,
        )?;
        Ok(bytes)
    }

    /// Writes the frame as an RGB PNG with the default (fast) compression. The file appears
    /// complete or not at all: it is written to a temporary file in the same folder and
    /// renamed over `path`.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        self.save_png_with(path, PngCompression::default()).map(|_| ())
    }

    /// [`Frame::save_png`] with a choice of compression; says how long each stage took.
    pub fn save_png_with(&self, path: &Path, compression: PngCompression) -> Result<PngTimes> {
        let started = Instant::now();
        let bytes = self.encode_png(compression).map_err(|e| Error::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let encode = started.elapsed();
        write_whole(path, &bytes)?;
        Ok(PngTimes {
            encode,
            write: started.elapsed() - encode,
            bytes: bytes.len(),
        })
    }
}

/// One channel's samples for [`save_exr`], rows top to bottom.
#[derive(Clone, Copy, Debug)]
pub enum ExrChannel<'a> {
    /// 32-bit float samples.
    F32(&'a [f32]),
    /// 32-bit unsigned samples.
    U32(&'a [u32]),
}

/// Writes `channels` (name, samples; `width × height` each) as one OpenEXR layer,
/// ZIP-compressed and lossless, whole or not at all.
pub fn save_exr(path: &Path, width: u32, height: u32, channels: &[(&str, ExrChannel)]) -> Result<()> {
    use exr::prelude::{AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, WritableImage};
    let image_error = |e: exr::error::Error| crate::Error::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let size = (width as usize, height as usize);
    let list = channels.iter().map(|&(name, samples)| {
        let samples = match samples {
            ExrChannel::F32(v) => FlatSamples::F32(v.to_vec()),
            ExrChannel::U32(v) => FlatSamples::U32(v.to_vec()),
        };
        AnyChannel::new(name, samples)
    });
    let channels = AnyChannels::sort(list.collect());
    let layer = Layer::new(size, LayerAttributes::default(), Encoding::SMALL_LOSSLESS, channels);
    let mut bytes = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut bytes)
        .map_err(image_error)?;
    write_whole(path, bytes.get_ref())
}

/// Writes an id pass as a 16-bit greyscale PNG, the background (`u32::MAX`) as 65535, whole
/// or not at all; `Ok(false)`, writing nothing, when an id is 65535 or more and so does not
/// fit (write it with [`save_exr`] then).
pub fn save_id_png(path: &Path, width: u32, height: u32, ids: &[u32]) -> Result<bool> {
    let narrow: Option<Vec<u16>> = ids
        .iter()
        .map(|&i| match i {
            u32::MAX => Some(u16::MAX),
            i => u16::try_from(i).ok().filter(|&i| i < u16::MAX),
        })
        .collect();
    let Some(narrow) = narrow else { return Ok(false) };
    let image_error = |e: image::ImageError| Error::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let grey = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(width, height, narrow)
        .ok_or_else(|| Error::Internal("an id pass of the wrong size".into()))?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    grey.write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(image_error)?;
    write_whole(path, bytes.get_ref())?;
    Ok(true)
}

/// Writes `bytes` to `path` so that the file appears complete or not at all: a temporary file
/// in the same folder, synced, then renamed over `path`.
pub(crate) fn write_whole(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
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
        .suffix(".part")
        .tempfile_in(folder)
        .map_err(io)?;
    tmp.as_file_mut().write_all(bytes).map_err(io)?;
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}
