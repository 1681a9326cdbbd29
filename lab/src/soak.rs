//! `ashade-lab soak N`: many frames of one prepared scene, watching resident memory.

use ashade::shading::Preset;
use ashade::{Error, Renderer, Result, Scene};

/// Resident memory over a soak run, MiB.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoakReport {
    /// After frame 100 (or the last, if fewer), once the caches have settled.
    pub settled: f64,
    /// The most seen over the run.
    pub peak: f64,
}

/// The process's resident memory in MiB, from `/proc/self/statm`; an error where it cannot
/// be read (the soak, or case 27 of the extremes, then has nothing to measure).
pub fn resident_mib() -> Result<f64> {
    let path = std::path::Path::new("/proc/self/statm");
    let statm = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.into(),
        source,
    })?;
    let pages: f64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .ok_or_else(|| Error::Internal(format!("{}: no resident size in {statm:?}", path.display())))?;
    Ok(pages * 4096.0 / (1 << 20) as f64)
}

/// Draws `frames` frames of the canonical Gooch sphere (64 stacks), calling `line` every 100
/// frames and at the end with the frame and resident MiB. Fails when memory grew by more
/// than 16 MiB after frame 100: something is created per frame and not freed.
pub fn soak(renderer: &mut Renderer, frames: usize, line: &mut dyn FnMut(usize, f64)) -> Result<SoakReport> {
    let mut scene = Scene::lecture_sphere(64)?;
    scene.set_preset(Preset::Gooch);
    let prepared = renderer.prepare(&scene)?;
    let mut report = SoakReport {
        settled: 0.0,
        peak: 0.0,
    };
    for i in 1..=frames {
        renderer.draw(&prepared)?;
        let rss = resident_mib()?;
        report.peak = report.peak.max(rss);
        if i == 100.min(frames) {
            report.settled = rss;
        }
        if i % 100 == 0 || i == frames {
            line(i, rss);
        }
    }
    if report.peak > report.settled + 16.0 {
        return Err(Error::Internal(format!(
            "resident memory grew by {:.1} MiB after frame 100",
            report.peak - report.settled
        )));
    }
    Ok(report)
}
