//! `ashade compare`: two PNGs against each other, CTS-style.

use super::args::CompareArgs;

/// Exit code of `compare` when the images differ past the limits.
const DIFFERENT: u8 = 3;

fn load_png(path: &std::path::Path) -> Result<image::RgbImage, ashade::Error> {
    ashade::scene::Texture::load(path).map(|t| {
        let rgb = ashade::metrics::rgba_to_rgb(&t.rgba);
        image::RgbImage::from_raw(t.width, t.height, rgb).unwrap_or_default()
    })
}

pub fn compare(args: &CompareArgs) -> anyhow::Result<u8> {
    use ashade::metrics;
    let (a, e) = (load_png(&args.actual)?, load_png(&args.expected)?);
    if a.dimensions() != e.dimensions() {
        return Err(ashade::Error::Image {
            path: args.actual.clone(),
            message: format!(
                "is {:?}, but {} is {:?}",
                a.dimensions(),
                args.expected.display(),
                e.dimensions()
            ),
        }
        .into());
    }
    let stats = metrics::image_error_stats(&a, &e);
    say!("{stats}");
    let mut different = false;
    if let Some(t) = args.threshold {
        let r = metrics::threshold_compare(&a, &e, t, args.deviation);
        say!(
            "{} pixels differ by more than {t}/255 within {} px",
            r.failed,
            args.deviation
        );
        if let Some(path) = &args.diff {
            ashade::Frame::from_rgb8(&r.difference).save_png(path)?;
        }
        different |= r.failed > 0;
    }
    if let Some(f) = args.flip {
        different |= stats.flip_mean > f;
    }
    Ok(if different { DIFFERENT } else { 0 })
}
