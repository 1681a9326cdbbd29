//! The output passes as files: which passes a frame draws ([`Pass`]), and each written beside
//! the colour image, as `ashade render --passes` and `ashade batch` write them.

use std::path::{Path, PathBuf};

use crate::frame::{save_exr, save_id_png, ExrChannel};
use crate::{DrawOptions, Frame, PngCompression, PngTimes, Result};

named! {
    /// An output pass.
    #[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
    #[serde(rename_all = "kebab-case")]
    pub enum Pass {
        /// The colour image.
        Color = "color",
        /// Distance along the view axis.
        Depth = "depth",
        /// Distance along the pixel's ray.
        DepthRay = "depth-ray",
        /// The shading normal in world space.
        Normal = "normal",
        /// The object's index in the scene.
        Id = "id",
    }
}

impl Pass {
    /// What a frame draws beside its colour for `passes`.
    pub fn draw_options(passes: &[Pass]) -> DrawOptions {
        DrawOptions {
            depth: passes.contains(&Pass::Depth) || passes.contains(&Pass::DepthRay),
            normal: passes.contains(&Pass::Normal),
            id: passes.contains(&Pass::Id),
            ..Default::default()
        }
    }
}

/// What [`write_passes`] wrote.
#[derive(Clone, Debug, Default)]
pub struct Written {
    /// The files, the colour's first where it was asked for.
    pub files: Vec<PathBuf>,
    /// How long the colour PNG took (zero when none was written).
    pub png: PngTimes,
}

/// Where pass `name` of an image written to `output` goes: beside it, `stem-name.ext`.
pub fn pass_path(output: &Path, name: &str, ext: &str) -> PathBuf {
    let stem = output
        .file_stem()
        .map_or_else(|| "ashade".into(), |s| s.to_string_lossy().into_owned());
    output.with_file_name(format!("{stem}-{name}.{ext}"))
}

/// Writes `passes` of `frame` (drawn through `camera`) for an image at `output`: the colour
/// there as a PNG (`float`: the unclamped colour as OpenEXR R, G, B, with the extension
/// .exr), depth and depth-ray as EXR `Z`, normal as EXR R, G, B, id as a 16-bit PNG (EXR u32
/// when an index does not fit); each beside `output` ([`pass_path`]), whole or not at all.
pub fn write_passes(
    frame: &Frame,
    camera: &crate::scene::Camera,
    output: &Path,
    passes: &[Pass],
    float: bool,
    compression: PngCompression,
) -> Result<Written> {
    use ExrChannel::{F32, U32};
    let (w, h) = (frame.width, frame.height);
    let mut written = Written::default();
    for pass in passes {
        let path = match pass {
            Pass::Color => continue,
            Pass::Depth | Pass::DepthRay => {
                let ray = *pass == Pass::DepthRay;
                let depth = match ray {
                    true => frame.ray_depth(camera),
                    false => frame.view_depth(camera),
                };
                let Some(depth) = depth else { continue };
                let path = pass_path(output, if ray { "depth-ray" } else { "depth" }, "exr");
                save_exr(&path, w, h, &[("Z", F32(&depth))])?;
                path
            }
            Pass::Normal => {
                let Some(n) = &frame.normal else { continue };
                let channel = |c: usize| -> Vec<f32> { n.iter().skip(c).step_by(3).copied().collect() };
                let (x, y, z) = (channel(0), channel(1), channel(2));
                let path = pass_path(output, "normal", "exr");
                save_exr(&path, w, h, &[("R", F32(&x)), ("G", F32(&y)), ("B", F32(&z))])?;
                path
            }
            Pass::Id => {
                let Some(ids) = &frame.ids else { continue };
                let png = pass_path(output, "id", "png");
                if save_id_png(&png, w, h, ids)? {
                    png
                } else {
                    let exr = pass_path(output, "id", "exr");
                    save_exr(&exr, w, h, &[("id", U32(ids))])?;
                    exr
                }
            }
        };
        written.files.push(path);
    }
    if passes.contains(&Pass::Color) {
        match &frame.float {
            Some(raw) if float => {
                let path = output.with_extension("exr");
                let channel = |c: usize| -> Vec<f32> { raw.iter().map(|p| p[c]).collect() };
                let (r, g, b) = (channel(0), channel(1), channel(2));
                save_exr(&path, w, h, &[("R", F32(&r)), ("G", F32(&g)), ("B", F32(&b))])?;
                written.files.insert(0, path);
            }
            _ => {
                written.png = frame.save_png_with(output, compression)?;
                written.files.insert(0, output.to_path_buf());
            }
        }
    }
    Ok(written)
}
