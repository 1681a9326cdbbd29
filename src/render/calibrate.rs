//! Measuring an OBJ mesh's share of the error on thumbnails, drawn on the renderer, before
//! the budget chooses; and the budget applied while planning ([`apply_budget`]), so that every
//! door follows a scene's `max_error` alike. The figures and how they carry on to the asked
//! size are the budget's ([`crate::budget::Calibration`]).
//!
//! Each OBJ object is drawn alone at every level of [`LOD_ERRORS`], at its full mesh and at
//! every sample count, against the full mesh's 16-sample reference, on two thumbnails of the
//! asked image: the same camera and aspect, half and a quarter of its height. Images at most
//! [`MEASURED_UP_TO`] pixels high are measured at their own size instead.

use std::sync::Arc;

use crate::budget::{
    apply_with, carried, choose_with, needs_calibration, Budget, Calibration, Choice, ObjectCalibration, Sampling,
    LOD_ERRORS, MEASURED_UP_TO,
};
use crate::mesh::Mesh;
use crate::reference::RefImage;
use crate::scene::{MeshSource, OutputFormat, Scene};
use crate::{DrawOptions, Renderer, Result};

/// What the thumbnails and the reference are drawn with: the very meshes and samples asked
/// for, whatever budget the scene names.
fn unbudgeted() -> crate::PrepareOptions {
    crate::PrepareOptions {
        budget: Budget::Off,
        ..Default::default()
    }
}

/// Draws `scene`'s only object at `size` against its full mesh's 16-sample reference: each
/// of `meshes` and then the full mesh, at each of `samples`. `mse[mesh][k]`.
fn thumbnail(
    r: &mut Renderer,
    scene: &Scene,
    size: (u32, u32),
    samples: &[Sampling],
    meshes: &[Arc<Mesh>],
) -> Result<Vec<Vec<f64>>> {
    let mut thumb = scene.clone();
    thumb.size = size;
    let (boxed, centre) = full_mesh_reference(r, &thumb)?;
    let full = thumb.objects[0].mesh.clone();
    meshes
        .iter()
        .chain([&full])
        .map(|m| {
            samples
                .iter()
                .map(|&s| {
                    let mut case = thumb.clone();
                    case.objects[0].mesh = m.clone();
                    case.samples = s.samples;
                    case.sample_shading = s.per_sample;
                    let p = r.prepare_with(&case, unbudgeted())?;
                    let frame = r.draw(&p)?;
                    Ok(crate::reference::frame_error(&frame, &boxed, &centre).0.rmse.powi(2))
                })
                .collect()
        })
        .collect()
}

/// The size `height` pixels high with the aspect of `size`.
fn with_height(size: (u32, u32), height: u32) -> (u32, u32) {
    let (w, h) = (size.0.max(1) as u64, size.1.max(1) as u64);
    (((w * height as u64 + h / 2) / h).max(1) as u32, height.max(1))
}

/// Measures every OBJ object of `scene` on its thumbnails (see the module docs), at each of
/// `supported` sample counts (those [`crate::budget::choose_with`] will choose among), for `scene`'s
/// own size. `progress(done, total, what)` is called before each object.
pub fn calibrate(
    r: &mut Renderer,
    scene: &Scene,
    supported: &[Sampling],
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Calibration> {
    let samples: Vec<Sampling> = if supported.is_empty() {
        vec![Sampling::plain(1)]
    } else {
        supported.to_vec()
    };
    let h = scene.size.1.max(1);
    let (big, half) = if h <= MEASURED_UP_TO {
        (scene.size, None)
    } else {
        (with_height(scene.size, h / 2), Some(with_height(scene.size, h / 4)))
    };
    let objs: Vec<usize> = (0..scene.objects.len())
        .filter(|&k| matches!(scene.objects[k].source, MeshSource::File(_)))
        .collect();
    let mut objects = Vec::new();
    let lods = r.lod_cache();
    for (done, &k) in objs.iter().enumerate() {
        progress(
            done,
            objs.len(),
            &format!(
                "measuring object {}'s {} levels of detail on a {}x{} thumbnail",
                k + 1,
                LOD_ERRORS.len(),
                big.0,
                big.1
            ),
        );
        let mut alone = scene.clone();
        alone.objects = vec![scene.objects[k].clone()];
        let meshes: Vec<Arc<Mesh>> = LOD_ERRORS
            .iter()
            .map(|&e| lods.simplified(&scene.objects[k].mesh, e))
            .collect();
        let at_big = thumbnail(r, &alone, big, &samples, &meshes)?;
        let at_half = match half {
            Some(size) => Some(thumbnail(r, &alone, size, &samples, &meshes)?),
            None => None,
        };
        objects.push(ObjectCalibration {
            object: k,
            size: big,
            samples: samples.clone(),
            share: carried(&at_big, at_half.as_deref(), big.1, h),
            meshes,
        });
    }
    progress(objs.len(), objs.len(), "levels of detail measured");
    Ok(Calibration { objects, lods })
}

/// The full mesh of `scene` drawn at 4×4 its resolution in float, clamped to [0, 1] per
/// sample like a UNORM target and box-filtered back: the reference an OBJ's levels of detail
/// are measured against. Also the full mesh at the pixel centres, with its coverage.
pub fn full_mesh_reference(r: &mut Renderer, scene: &Scene) -> Result<(RefImage, RefImage)> {
    let (w, h) = scene.size;
    let mut float = |size: (u32, u32)| -> Result<crate::Frame> {
        let mut s = scene.clone();
        s.size = size;
        s.samples = 1;
        s.output = OutputFormat::Float;
        let p = r.prepare_with(&s, unbudgeted())?;
        r.draw_with(
            &p,
            DrawOptions {
                coverage: true,
                ..Default::default()
            },
        )
    };
    let missing = || crate::Error::Internal("no float readback for the full-mesh reference".into());
    let colour = |v: [f32; 4]| {
        glam::DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64).clamp(glam::DVec3::ZERO, glam::DVec3::ONE)
    };
    let big = float((4 * w, 4 * h))?;
    let big_px = big.float.as_ref().ok_or_else(missing)?;
    let mut boxed = Vec::with_capacity(w as usize * h as usize);
    for y in 0..h as usize {
        for x in 0..w as usize {
            let mut sum = glam::DVec3::ZERO;
            for sy in 0..4 {
                for sx in 0..4 {
                    sum += colour(big_px[(4 * y + sy) * 4 * w as usize + 4 * x + sx]);
                }
            }
            boxed.push(sum / 16.0);
        }
    }
    let small = float((w, h))?;
    let centre = RefImage {
        width: w,
        height: h,
        color: small
            .float
            .as_ref()
            .ok_or_else(missing)?
            .iter()
            .map(|&v| colour(v))
            .collect(),
        covered: small.covered.clone().ok_or_else(missing)?,
    };
    let boxed = RefImage {
        width: w,
        height: h,
        color: boxed,
        covered: centre.covered.clone(),
    };
    Ok((boxed, centre))
}

/// Applies the budget `rule` asks of `scene` on `r`'s device: the samplings it offers, OBJ
/// meshes' levels measured on thumbnails first, then the choice. A budget out of reach, or
/// thumbnails that could not be drawn, add a warning to `scene.warnings`; the budgeted scene
/// asks for no budget of its own any more.
pub(crate) fn apply_budget(r: &mut Renderer, scene: &mut Scene, rule: Budget) -> Result<Option<Choice>> {
    let Some((max_error, choose_samples)) = rule.resolve(scene)? else {
        return Ok(None);
    };
    scene.max_error = None;
    let samples = match choose_samples {
        true => Sampling::options(&r.supported_sample_counts(), r.device().sample_rate_shading()),
        false => vec![Sampling {
            samples: scene.samples,
            per_sample: scene.shades_per_sample(),
        }],
    };
    let mut calibration = Calibration {
        lods: r.lod_cache(),
        ..Calibration::default()
    };
    if needs_calibration(scene) {
        let started = std::time::Instant::now();
        let say = r.progress();
        let said = |what: &str| {
            if let Some(say) = &say {
                say(&format!("error budget: {what}"));
            }
        };
        match calibrate(r, scene, &samples, &mut |done, total, what| {
            if done < total {
                said(what);
            }
        }) {
            Ok(c) => {
                if !c.is_empty() {
                    said(&format!(
                        "levels of detail measured in {:.2} s",
                        started.elapsed().as_secs_f64()
                    ));
                }
                calibration = c
            }
            // The model can still choose; a device that cannot draw the render itself fails
            // later with its own error.
            Err(e) => scene.warnings.push(format!(
                "the error budget could not measure the levels of detail ({e}); choosing by the error model alone"
            )),
        }
        r.record_stage("budget thumbnails", started.elapsed());
    }
    let mut choice = choose_with(scene, max_error, &samples, &calibration);
    if !choice.reachable {
        scene.warnings.push(format!(
            "the error budget {max_error} is below what this device reaches (predicted RMSE {:.5} at best); rendering the best it can",
            choice.predicted
        ));
    }
    apply_with(scene, &mut choice, &calibration)?;
    Ok(Some(choice))
}
