//! `ashade-lab extremes`: the largest error against the f64 reference rasteriser as the
//! parameters go to their extremes — Phong exponent, light angle to grazing, distance from the
//! origin, near/far ratio.
//!
//! Each case renders the canonical sphere (per-pixel Phong, a float attachment with the final
//! clamp off) and compares the clamped values with the reference's over the pixels that the
//! reference covers and whose neighbours one pixel away are covered too (edges move by a pixel
//! between f32 and f64 and are the conformance suite's business, not precision's).

use glam::{DMat4, DVec3};

use ashade::reference::rasterize;
use ashade::scene::Light;
use ashade::shading::Preset;
use ashade::{Renderer, Result, Scene};

/// One row of the precision report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ExtremeRow {
    /// What is pushed.
    pub parameter: String,
    /// Its value.
    pub value: String,
    /// Largest per-channel difference against the reference, in [0, 1].
    pub max_error: f64,
    /// The same in 8-bit steps.
    pub max_steps: f64,
    /// Pixels compared.
    pub pixels: usize,
    /// Whether every raw value was finite.
    pub finite: bool,
}

fn base() -> Result<Scene> {
    let mut s = Scene::lecture_sphere(64)?;
    s.size = (128, 128);
    s.set_preset(Preset::Phong);
    s.output = ashade::scene::OutputFormat::Float;
    Ok(s)
}

fn measure(r: &mut Renderer, parameter: &str, value: String, gpu: &Scene, reference: &Scene) -> Result<ExtremeRow> {
    let frame = r.render(gpu)?;
    let raw = frame.float.unwrap_or_default();
    let want = rasterize(reference);
    let (w, h) = (want.width as i64, want.height as i64);
    let covered = |x: i64, y: i64| x >= 0 && y >= 0 && x < w && y < h && want.covered[(y * w + x) as usize];
    let (mut max, mut pixels) = (0.0f64, 0);
    for y in 0..h {
        for x in 0..w {
            let inner = [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)]
                .iter()
                .all(|(dx, dy)| covered(x + dx, y + dy));
            if !inner {
                continue;
            }
            let i = (y * w + x) as usize;
            for (g, e) in raw[i].iter().zip(want.color[i].to_array()) {
                max = max.max(((*g as f64).clamp(0.0, 1.0) - e).abs());
            }
            pixels += 1;
        }
    }
    Ok(ExtremeRow {
        parameter: parameter.into(),
        value,
        max_error: max,
        max_steps: max * 255.0,
        pixels,
        finite: raw.iter().all(|p| p.iter().all(|v| v.is_finite())),
    })
}

/// Runs every case.
pub fn extremes(r: &mut Renderer) -> Result<Vec<ExtremeRow>> {
    let mut rows = Vec::new();
    for p in [0.0f32, 1.0, 32.0, 1e4, 1e30] {
        let mut s = base()?;
        s.objects[0].material.shininess = p;
        rows.push(measure(r, "Phong exponent p", format!("{p:e}"), &s, &s)?);
    }
    for degrees in [90.0f64, 10.0, 1.0, 0.1, 0.01, 0.0] {
        // The light at `degrees` above the horizon of the sphere's right-hand limb, seen
        // from the eye: n·l → 0 over the lit side's edge.
        let mut s = base()?;
        let e = degrees.to_radians();
        s.set_light(Light::Directional {
            direction: DVec3::new(e.cos(), 0.0, e.sin()),
            color: [0.8; 3],
        });
        rows.push(measure(
            r,
            "light elevation above the view plane (deg)",
            format!("{degrees}"),
            &s,
            &s,
        )?);
    }
    for t in [0.0f64, 1e3, 1e5, 1e6, 1e7] {
        // Everything moved by t; the reference stays at the origin, where f64 is exact.
        let reference = base()?;
        let mut s = base()?;
        let d = DVec3::splat(t);
        s.camera.eye += d;
        s.camera.target += d;
        s.objects[0].transform = DMat4::from_translation(d);
        rows.push(measure(
            r,
            "translation of scene and camera",
            format!("{t:e}"),
            &s,
            &reference,
        )?);
    }
    for ratio in [1e2f64, 1e5, 1e8, 1e11] {
        let mut s = base()?;
        s.camera.near = 1e-4;
        s.camera.far = 1e-4 * ratio;
        if s.camera.far <= 4.0 {
            s.camera.near = 4.0 / ratio * 0.5;
            s.camera.far = 4.0;
        }
        rows.push(measure(r, "far / near", format!("{ratio:e}"), &s, &s)?);
    }
    Ok(rows)
}

/// The report as a Markdown table.
pub fn extremes_markdown(rows: &[ExtremeRow], device: &str) -> String {
    let mut s = format!(
        "Device: {device}. Canonical sphere, 64 stacks, per-pixel Phong, 128x128; max difference from the f64 \
         reference over interior pixels.\n\n| parameter | value | max error | in 8-bit steps | pixels | all finite |\n|---|---:|---:|---:|---:|---|\n"
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {:.2e} | {:.3} | {} | {} |\n",
            r.parameter, r.value, r.max_error, r.max_steps, r.pixels, r.finite
        );
    }
    s
}
