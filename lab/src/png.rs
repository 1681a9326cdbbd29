//! `ashade-lab png`: encode time and file size of the PNG encoder's settings on a real
//! frame, from which the default of `--png-compression` is chosen.

use std::time::Instant;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::ImageEncoder as _;

use ashade::stats::quartiles;
use ashade::{Frame, PngCompression, Result};

/// One encoder setting measured.
#[derive(Clone, Debug)]
pub struct PngRow {
    /// The setting, as `--png-compression` names it where it is one of them.
    pub setting: String,
    /// Median encode time into memory, ms.
    pub encode_ms: f64,
    /// Bytes of PNG.
    pub bytes: usize,
}

/// Encodes `frame` `repeats` times with each of the three `--png-compression` settings and a
/// few other filter choices, interleaved.
pub fn png_settings(frame: &Frame, repeats: usize) -> Result<Vec<PngRow>> {
    let mut settings: Vec<(String, CompressionType, FilterType)> = PngCompression::ALL
        .iter()
        .map(|c| {
            let (comp, filter) = c.encoder_settings();
            (format!("{} ({comp:?}, {filter:?})", c.name()), comp, filter)
        })
        .collect();
    for (comp, filter) in [
        (CompressionType::Fast, FilterType::Adaptive),
        (CompressionType::Fast, FilterType::Sub),
        (CompressionType::Fast, FilterType::Paeth),
        (CompressionType::Fast, FilterType::NoFilter),
        (CompressionType::Uncompressed, FilterType::NoFilter),
    ] {
        settings.push((format!("({comp:?}, {filter:?})"), comp, filter));
    }
    let rgb = frame.to_rgb8();
    let mut times = vec![Vec::new(); settings.len()];
    let mut sizes = vec![0; settings.len()];
    for _ in 0..repeats.max(1) {
        for (k, (_, comp, filter)) in settings.iter().enumerate() {
            let mut bytes = Vec::new();
            let started = Instant::now();
            PngEncoder::new_with_quality(&mut bytes, *comp, *filter)
                .write_image(&rgb, frame.width, frame.height, image::ExtendedColorType::Rgb8)
                .map_err(|e| ashade::Error::Image {
                    path: "(memory)".into(),
                    message: e.to_string(),
                })?;
            times[k].push(started.elapsed().as_secs_f64() * 1e3);
            sizes[k] = bytes.len();
        }
    }
    Ok(settings
        .into_iter()
        .zip(times)
        .zip(sizes)
        .map(|(((setting, _, _), t), bytes)| PngRow {
            setting,
            encode_ms: quartiles(t).1,
            bytes,
        })
        .collect())
}

/// The table as Markdown.
pub fn png_markdown(rows: &[PngRow], what: &str) -> String {
    let mut md = format!("{what}. Median encode time into memory; the settings interleaved.\n\n| setting | encode ms | KiB |\n|---|---:|---:|\n");
    for r in rows {
        md += &format!(
            "| {} | {:.1} | {:.0} |\n",
            r.setting,
            r.encode_ms,
            r.bytes as f64 / 1024.0
        );
    }
    md
}
