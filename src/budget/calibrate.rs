//! What thumbnails measured of an OBJ mesh's share of the error, before choosing (they are
//! drawn by [`crate::calibrate`]), and how a thumbnail's figures carry on to the asked size.
//!
//! The level-of-detail model is fitted on two smooth meshes (the teapot and fandisk). On the
//! scanned bunny it breaks where it matters: the chooser takes the coarsest level predicted
//! within a budget, and the bunny's chosen levels measured well above their prediction.
//! Neither the simplifier's distance nor a level's normal deviation tells the bunny apart from
//! the teapot, and a level's error does not add to the full mesh's aliasing as the model has
//! it (docs/bench/error-model.md and lod-heldout.csv give the figures).
//!
//! So before choosing, each OBJ object is drawn alone at every level of [`LOD_ERRORS`], at its
//! full mesh and at every sample count, against the full mesh's 16-sample reference, on two
//! thumbnails of the asked image: the same camera and aspect, half and a quarter of its height.
//! Each configuration's MSE is carried on from the larger thumbnail to the asked height at the
//! rate the two show (see [`carried`]). Images at most [`MEASURED_UP_TO`] pixels high are
//! measured at their own size instead.

use std::sync::Arc;

use super::levels::{LodCache, Options};
use super::{Sampling, LOD_ERRORS};
use crate::mesh::Mesh;
use crate::scene::{MeshSource, Scene};
use crate::shading::Preset;

/// Images up to this height are measured at their own size: their thumbnails would be too
/// small to tell how the error grows.
pub const MEASURED_UP_TO: u32 = 128;

/// What the thumbnails measured, per OBJ object of a scene.
#[derive(Clone, Debug, Default)]
pub struct Calibration {
    pub(crate) objects: Vec<ObjectCalibration>,
    /// Where levels of detail are simplified and kept: the measuring renderer's, or a
    /// cache of its own for a choice made without a device.
    pub(crate) lods: Arc<LodCache>,
}

/// One object's thumbnails.
#[derive(Clone, Debug)]
pub(crate) struct ObjectCalibration {
    /// Object index in the scene.
    pub object: usize,
    /// The larger thumbnail's size (the asked size, where that was measured).
    pub size: (u32, u32),
    /// The samplings measured: those the choice is made among.
    pub samples: Vec<Sampling>,
    /// `share[level][k]`: the object's MSE above the 8-bit floor at each level of
    /// [`LOD_ERRORS`] and then its full mesh, at `samples[k]`, carried on to the asked height.
    pub share: Vec<Vec<f64>>,
    /// Each level's mesh.
    pub meshes: Vec<Arc<Mesh>>,
}

impl Calibration {
    /// The calibration of object `k`, where it was measured for these sample counts.
    pub(super) fn object(&self, k: usize, samples: &[Sampling]) -> Option<&ObjectCalibration> {
        self.objects.iter().find(|c| c.object == k && c.samples == samples)
    }

    /// The mesh measured for object `k` at level `e`.
    pub(super) fn mesh(&self, k: usize, e: f32) -> Option<Arc<Mesh>> {
        let c = self.objects.iter().find(|c| c.object == k)?;
        let i = LOD_ERRORS.iter().position(|&l| l == e)?;
        c.meshes.get(i).cloned()
    }

    /// Whether any object was measured.
    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }
}

/// Whether choosing for `scene` measures thumbnails first: it has an OBJ mesh.
pub fn needs_calibration(scene: &Scene) -> bool {
    scene.objects.iter().any(|o| matches!(o.source, MeshSource::File(_)))
}

/// How a configuration's MSE may change per doubling of the height, as a power of 2:
/// the full mesh's aliasing lies along its outline and falls, at most as fast as the outline's
/// length against the image's area (to 1/2; a scan's sparkle can fall faster, to about 1/3 on
/// the bunny, but from thumbnails of 64 and 128 pixels a rate that fast was carried on too
/// far); a level's MSE never falls (its own departure from the full mesh covers a fixed
/// fraction of the image, and details a thumbnail blurs away show at a larger size) and at most
/// doubles.
const FULL_RATE: (f64, f64) = (-1.0, 0.0);
const LEVEL_RATE: (f64, f64) = (0.0, 1.0);

/// `mse[level][k]` measured on a thumbnail `big` pixels high and, where given, on one half as
/// high, carried on to `asked` pixels: each configuration at the rate the two show, within
/// [`LEVEL_RATE`] (the full mesh, last, within [`FULL_RATE`]); then made never smaller for a
/// coarser level (what a thumbnail happens to hide at one level is not trusted to stay hidden
/// at the asked size), and taken above the 8-bit floor.
pub(crate) fn carried(at_big: &[Vec<f64>], at_half: Option<&[Vec<f64>]>, big: u32, asked: u32) -> Vec<Vec<f64>> {
    let mut mse = at_big.to_vec();
    let doublings = (asked as f64 / big.max(1) as f64).log2().max(0.0);
    let full = mse.len().saturating_sub(1);
    if let Some(at_half) = at_half {
        for (i, (levels, smaller)) in mse.iter_mut().zip(at_half).enumerate() {
            let (lo, hi) = if i == full { FULL_RATE } else { LEVEL_RATE };
            for (a, &b) in levels.iter_mut().zip(smaller) {
                if *a > 0.0 && b > 0.0 {
                    *a *= ((*a / b).log2().clamp(lo, hi) * doublings).exp2();
                }
            }
        }
    }
    for i in (0..full).rev() {
        let finer = mse[i + 1].clone();
        for (a, b) in mse[i].iter_mut().zip(finer) {
            *a = a.max(b);
        }
    }
    let floor2 = crate::metrics::EIGHT_BIT_FLOOR * crate::metrics::EIGHT_BIT_FLOOR;
    mse.iter()
        .map(|l| l.iter().map(|m| (m - floor2).max(0.0)).collect())
        .collect()
}

/// Replaces an OBJ object's shares, `options`, by what `c` measured; its levels' triangles
/// become the measured meshes' own.
pub(super) fn measured(options: &mut Options, c: &ObjectCalibration) {
    if c.share.len() == options.share.len() {
        options.share = c.share.clone();
    }
    for (level, m) in options.levels.iter_mut().zip(&c.meshes) {
        level.triangles = m.triangle_count() as f64;
    }
    options.measured_on = Some(c.size);
}

/// `obj`'s mesh (with its material) in `base`'s place, scaled and moved so that its bounding
/// sphere is the canonical unit sphere, shaded by `preset`.
pub fn on_camera(obj: &Scene, base: &Scene, preset: Preset) -> Scene {
    let mut scene = base.clone();
    let mut object = obj.objects[0].clone();
    let (middle, reach) = super::bounding_sphere(&object.mesh);
    let reach = reach.max(1e-30);
    object.transform =
        glam::DMat4::from_scale(glam::DVec3::splat(1.0 / reach)) * glam::DMat4::from_translation(-middle);
    scene.objects = vec![object];
    scene.set_preset(preset);
    scene.set_silhouettes(None);
    scene.warnings.clear();
    scene
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floor2() -> f64 {
        crate::metrics::EIGHT_BIT_FLOOR * crate::metrics::EIGHT_BIT_FLOOR
    }

    #[test]
    fn each_configuration_is_carried_on_at_the_rate_two_thumbnails_show_within_bounds() {
        // Two levels and the full mesh, one sample count, from 192 pixels to 768 (2 doublings).
        // The first level doubles per doubling: carried on at that rate (×4). The second grows
        // 8× per doubling: capped at 2× (×4). The full mesh falls 8× per doubling: capped at 2×
        // (÷4).
        let big = vec![vec![4e-4], vec![8e-4], vec![16e-4]];
        let half = vec![vec![2e-4], vec![1e-4], vec![128e-4]];
        let out = carried(&big, Some(&half), 192, 768);
        let close = |a: f64, b: f64| (a - (b - floor2())).abs() < 1e-12;
        assert!(close(out[2][0], 4e-4), "{out:?}");
        assert!(close(out[1][0], 32e-4), "{out:?}");
        assert!(
            close(out[0][0], 32e-4),
            "a coarser level never less than a finer: {out:?}"
        );
        // A level whose error falls is not carried down; the full mesh whose error grows is
        // not carried up.
        let out = carried(&[vec![4e-4], vec![4e-4]], Some(&[vec![8e-4], vec![2e-4]]), 192, 768);
        assert!(close(out[0][0], 4e-4) && close(out[1][0], 4e-4), "{out:?}");
        // Without a second thumbnail, or at the thumbnail's own size, as measured (levels
        // that already err more the coarser they are).
        let ordered = vec![vec![16e-4], vec![8e-4], vec![4e-4]];
        let as_measured: Vec<Vec<f64>> = ordered.iter().map(|l| vec![l[0] - floor2()]).collect();
        let near = |a: &[Vec<f64>]| a.iter().zip(&as_measured).all(|(x, y)| (x[0] - y[0]).abs() < 1e-12);
        assert!(near(&carried(&ordered, None, 192, 768)), "{as_measured:?}");
        assert!(near(&carried(&ordered, Some(&half), 192, 192)), "{as_measured:?}");
    }

    #[test]
    fn a_coarser_level_never_errs_less_than_a_finer_one_nor_than_the_full_mesh() {
        let mse = vec![vec![1.0, 0.2], vec![3.0, 0.1], vec![0.0, 0.4]];
        let out = carried(&mse, None, 192, 192);
        let f = floor2();
        assert_eq!(
            out,
            vec![vec![3.0 - f, 0.4 - f], vec![3.0 - f, 0.4 - f], vec![0.0, 0.4 - f]]
        );
    }
}
