//! `ashade-lab mesh-order`: each OBJ in file order against reordered for the vertex cache
//! and fetch (meshoptimizer), the two orders' frames interleaved.

use serde::Serialize;

use crate::ab;
use ashade::bench::BenchConfig;
use ashade::shading::Preset;
use ashade::{Renderer, Result, Scene};

/// One mesh drawn in file order and reordered (see [`ashade::mesh::Mesh::optimize`]).
#[derive(Clone, Debug, Serialize)]
pub struct MeshOrderRow {
    /// The OBJ file.
    pub mesh: String,
    /// Triangles.
    pub triangles: usize,
    /// Mode.
    pub mode: String,
    /// Median frame time in file order, ms.
    pub file_order_ms: f64,
    /// Median frame time reordered, ms.
    pub optimized_ms: f64,
    /// Whether both orders gave the same image (they should: only the order differs).
    pub same_image: bool,
}

/// Times each OBJ in file order and reordered, at `size`, in flat and Phong shading.
pub fn mesh_order(
    r: &mut Renderer,
    paths: &[std::path::PathBuf],
    size: (u32, u32),
    cfg: &BenchConfig,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<MeshOrderRow>> {
    let modes = [Preset::Flat, Preset::Phong];
    let total = paths.len() * modes.len();
    let mut rows = Vec::new();
    for (i, path) in paths.iter().enumerate() {
        for (j, &mode) in modes.iter().enumerate() {
            progress(i * modes.len() + j, total, &format!("{} {mode}", path.display()));
            // Both orders prepared, then their frames alternated, so drift in the machine's
            // speed falls on both alike.
            let mut prepared = Vec::new();
            let mut triangles = 0;
            for optimize in [false, true] {
                let mut scene = Scene::from_obj(path)?;
                let mesh = ashade::mesh::load_obj(
                    path,
                    &ashade::mesh::ObjOptions {
                        reorder: Some(optimize),
                        policy: None,
                    },
                )?
                .mesh;
                triangles = mesh.triangle_count();
                scene.objects[0].mesh = std::sync::Arc::new(mesh);
                scene.size = size;
                scene.set_preset(mode);
                prepared.push(r.prepare(&scene)?);
            }
            let (times, images) = ab::interleave(r, &prepared, cfg)?;
            rows.push(MeshOrderRow {
                mesh: path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                triangles,
                mode: mode.name(),
                file_order_ms: times[0],
                optimized_ms: times[1],
                same_image: images[0] == images[1],
            });
        }
    }
    progress(total, total, "done");
    Ok(rows)
}

/// The Markdown table of `rows`, measured on `device` with `frames` frames per order.
pub fn mesh_order_markdown(rows: &[MeshOrderRow], device: &str, frames: usize) -> String {
    let mut md = format!(
        "Device: {device}, 1920x1080, median of {frames} frames.\n\n\
         | mesh | triangles | mode | file order ms | reordered ms | speed-up | same image |\n\
         |---|---:|---|---:|---:|---:|---|\n"
    );
    for r in rows {
        md += &format!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2}x | {} |\n",
            r.mesh,
            r.triangles,
            r.mode,
            r.file_order_ms,
            r.optimized_ms,
            r.file_order_ms / r.optimized_ms,
            r.same_image
        );
    }
    md
}
