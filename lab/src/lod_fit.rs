//! `ashade-lab lod-fit`: every level of detail of the calibration meshes in every mode,
//! measured against the full mesh (docs/bench/lod.csv, what [`ashade::bench::LodModel`] is
//! fitted to).

use std::sync::Arc;

use serde::Serialize;

use crate::budget::{measure_lods, obj_scene, solid_base, views};
use ashade::bench::BenchConfig;
use ashade::budget::on_camera;
use ashade::budget::{self, Sampling};
use ashade::mesh::Mesh;
use ashade::shading::Preset;
use ashade::{Renderer, Result};

/// The meshes the level-of-detail model is calibrated on (`ashade-lab lod-fit`): others
/// than those `--budget` verifies it on, so that check is out of sample.
pub const CALIBRATION_MESHES: [&str; 2] = ["teapot", "fandisk"];

/// One measured level of detail of a calibration mesh: the columns of lod.csv.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct LodRow {
    /// Mesh name.
    pub mesh: String,
    /// Mode.
    pub mode: String,
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// Camera distance from the mesh's centre (its bounding sphere has radius 1).
    pub distance: f64,
    /// Projected radius, pixels.
    pub radius_px: f64,
    /// Silhouette length against the circle of that radius ([`budget::silhouette_px`]).
    pub outline_scale: f64,
    /// The level's error as a fraction of the mesh's extent (0: the full mesh).
    pub lod: f64,
    /// That error as a fraction of the bounding radius, ε·D/ρ.
    pub relative: f64,
    /// Samples per pixel.
    pub samples: u32,
    /// RMSE against the full mesh at 16 samples a pixel.
    pub rmse: f64,
}

/// Measures every level of detail of `meshes` ([`CALIBRATION_MESHES`] for the data
/// [`ashade::bench::LodModel`] is fitted to) in every mode, at 2 sizes and 2 distances, against
/// the full mesh. Meshes without texture coordinates get spherical ones (and the built-in
/// checker) for the textured mode.
pub fn lod_calibration(
    r: &mut Renderer,
    cfg: &BenchConfig,
    meshes: &[&str],
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<LodRow>> {
    let sizes = [(256, 256), (960, 540)];
    let distances = [2.5, 6.0];
    let supported = r.supported_sample_counts();
    let samples = Sampling::counts(&supported.iter().copied().filter(|&s| s <= 4).collect::<Vec<_>>());
    let total = meshes.len() * Preset::ALL.len() * sizes.len() * distances.len();
    let mut rows = Vec::new();
    let mut done = 0;
    for &mesh in meshes {
        let not_obj = || ashade::Error::limit("--meshes", mesh, "teapot, fandisk, spot or bunny");
        if !["teapot", "fandisk", "spot", "bunny"].contains(&mesh) {
            return Err(not_obj());
        }
        let mut obj = obj_scene(mesh)?.ok_or_else(not_obj)?;
        if obj.objects[0].mesh.texcoords.is_none() {
            let mut m = (*obj.objects[0].mesh).clone();
            m.texcoords = Some(spherical_uvs(&m));
            obj.objects[0].mesh = Arc::new(m);
        }
        if obj.objects[0].material.texture.is_none() {
            obj.objects[0].material.texture = Some(ashade::scene::Texture::checker());
        }
        for (preset, size, distance) in views(&sizes, &distances) {
            progress(
                done,
                total,
                &format!("lod: {mesh} {preset} {}x{} at {distance}", size.0, size.1),
            );
            done += 1;
            let base = solid_base(preset, size, distance, mesh)?;
            let scene = on_camera(&obj, &base, preset);
            let o = &scene.objects[0];
            let radius_px = budget::projected_radius(&scene, o);
            let outline_scale = (budget::silhouette_px(&scene, o) / (2.0 * std::f64::consts::PI * radius_px)).max(1.0);
            let (lo, hi) = o.mesh.bounds();
            let extent = (hi - lo).max_element();
            let (_, reach) = budget::bounding_sphere(&o.mesh);
            for (_, lod, s, rmse, _) in measure_lods(r, cfg, &scene, &samples)? {
                rows.push(LodRow {
                    mesh: mesh.into(),
                    mode: preset.name(),
                    width: size.0,
                    height: size.1,
                    distance,
                    radius_px,
                    outline_scale,
                    lod: lod as f64,
                    relative: lod as f64 * extent / reach.max(1e-30),
                    samples: s.samples,
                    rmse,
                });
            }
        }
    }
    progress(total, total, "done");
    Ok(rows)
}

/// Texture coordinates from the direction of each vertex from the centre of the bounds.
fn spherical_uvs(m: &Mesh) -> Vec<[f32; 2]> {
    let (lo, hi) = m.bounds();
    let middle = (lo + hi) * 0.5;
    (0..m.positions.len())
        .map(|i| {
            let d = (m.position(i) - middle).normalize_or(glam::DVec3::Y);
            let u = d.z.atan2(d.x) / std::f64::consts::TAU + 0.5;
            let v = d.y.clamp(-1.0, 1.0).acos() / std::f64::consts::PI;
            [u as f32, v as f32]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lod_fit_names_a_mesh_it_cannot_measure() {
        let mut r = crate::test_renderer();
        let cfg = BenchConfig {
            frames: 1,
            ..BenchConfig::quick()
        };
        let e = lod_calibration(&mut r, &cfg, &["sphere"], &mut |_, _, _| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("--meshes") && e.contains("sphere"), "{e}");
    }
}
