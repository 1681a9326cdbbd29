//! `ashade bench --mesh-order`: each OBJ in file order against reordered for the vertex cache
//! and fetch (meshoptimizer), the two orders' frames interleaved. And, in `ashade bench --ab`,
//! the procedural solids' quads row by row against in tiles ([`grid_order`]).

use serde::Serialize;

use super::{ab, BenchConfig};
use crate::shading::Preset;
use crate::{Renderer, Result, Scene};

/// One mesh drawn in file order and reordered (see [`crate::mesh::Mesh::optimize`]).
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
                let mesh = crate::mesh::load_obj_ordered(path, Some(optimize))?.mesh;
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
                mode: mode.name().into(),
                file_order_ms: times[0],
                optimized_ms: times[1],
                same_image: images[0] == images[1],
            });
        }
    }
    progress(total, total, "done");
    Ok(rows)
}

/// The procedural solids built row by row (as before tiles) against in tiles (see
/// `mesh/procedural.rs`), the two orders' frames interleaved: the sphere at each of `stacks`
/// and the torus at 128 segments, at each of `sizes`, in flat, Gouraud and Phong shading.
/// `mesh` names the solid and the size; *file order* is the rows, *reordered* the tiles.
pub fn grid_order(
    r: &mut Renderer,
    stacks: &[u32],
    sizes: &[(u32, u32)],
    cfg: &BenchConfig,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<MeshOrderRow>> {
    use crate::mesh::{torus_in, uv_sphere_in, GridOrder};
    let modes = [Preset::Flat, Preset::Gouraud, Preset::Phong];
    let mut solids: Vec<(u32, bool)> = stacks.iter().map(|&n| (n, false)).collect();
    solids.push((128, true));
    let total = solids.len() * sizes.len() * modes.len();
    let mut rows = Vec::new();
    for &(n, is_torus) in &solids {
        for &size in sizes {
            for &mode in &modes {
                let mut prepared = Vec::new();
                let mut name = String::new();
                for order in [GridOrder::Rows, GridOrder::Tiles] {
                    let mut scene = super::scene_for(mode, 2, 1, size)?;
                    let mesh = if is_torus {
                        scene.camera.eye = glam::DVec3::new(0.0, 1.5, 3.0);
                        torus_in(n, order)?
                    } else {
                        uv_sphere_in(n, order)?
                    };
                    name = format!("{}, {}x{}", mesh.name, size.0, size.1);
                    scene.objects[0].mesh = std::sync::Arc::new(mesh);
                    prepared.push(r.prepare(&scene)?);
                }
                progress(rows.len(), total, &format!("vertex order: {name} {mode}"));
                let (times, images) = ab::interleave(r, &prepared, cfg)?;
                rows.push(MeshOrderRow {
                    mesh: name,
                    triangles: prepared[0].triangles(),
                    mode: mode.name().into(),
                    file_order_ms: times[0],
                    optimized_ms: times[1],
                    same_image: images[0] == images[1],
                });
            }
        }
    }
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
