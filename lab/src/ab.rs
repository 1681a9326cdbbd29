//! `ashade-lab ab`: two ways of drawing the same image, timed in one process with their
//! frames interleaved (A, B, A, B, …) so drift in the machine's speed falls on both alike.
//!
//! - **Culling**: every face drawn against back faces culled where the mesh is closed, over
//!   the procedural solids and the OBJ meshes given; open meshes are listed too, and are not
//!   culled (their ratio is noise).
//! - **Flat layout**: flat shading of the mesh de-indexed (three vertices per triangle, the
//!   former layout) against the renderer's provoking-vertex list, with Gouraud timed in the
//!   same rounds as the yardstick flat should not lose much to; over the sphere, the torus and
//!   the OBJ meshes given.
//! - **Normal format**: vertex normals as three floats against octahedral 2×16-bit, with
//!   each one's error against the exact sphere: a trade, so both time and error are given.
//!
//! Each row says how many pixels differ between the variants: culling and the flat layouts
//! change none.

use std::path::PathBuf;

use serde::Serialize;

use crate::ms;
use ashade::bench::BenchConfig;
use ashade::reference::exact_supersampled;
use ashade::shading::Preset;
use ashade::stats::quartiles;
use ashade::{DrawOptions, NormalFormat, PrepareOptions, Prepared, Readback, Renderer, Result, Scene};

/// One scene drawn as before this work, with culling off, and with it on.
#[derive(Clone, Debug, Serialize)]
pub struct CullRow {
    /// What was drawn.
    pub scene: String,
    /// Triangles.
    pub triangles: usize,
    /// Mode.
    pub mode: String,
    /// Output size, WxH.
    pub size: String,
    /// What the renderer chose with culling allowed, and why.
    pub choice: String,
    /// Median frame as drawn before culling (every face, the mesh de-indexed, the colour
    /// copied to a readback buffer), ms.
    pub before_ms: f64,
    /// Median frame, every face drawn, ms.
    pub off_ms: f64,
    /// Median frame, culling allowed, ms.
    pub on_ms: f64,
    /// Pixels whose RGBA differs between the two.
    pub differing_pixels: usize,
}

/// Flat shading de-indexed and as the renderer lays it out, and Gouraud, on one scene.
#[derive(Clone, Debug, Serialize)]
pub struct FlatRow {
    /// What was drawn.
    pub scene: String,
    /// Output size, WxH.
    pub size: String,
    /// Triangles.
    pub triangles: usize,
    /// Vertices uploaded de-indexed.
    pub deindexed_vertices: usize,
    /// Vertices uploaded as the provoking-vertex list.
    pub flat_vertices: usize,
    /// Vertices uploaded for Gouraud.
    pub gouraud_vertices: usize,
    /// Median frame, flat de-indexed (the former layout), ms.
    pub deindexed_ms: f64,
    /// Median frame, flat as the renderer lays it out, ms.
    pub flat_ms: f64,
    /// Median frame, Gouraud, ms.
    pub gouraud_ms: f64,
    /// Median frame, flat interleaved with Gouraud alone (three times the frames).
    pub pair_flat_ms: f64,
    /// Median frame, Gouraud, in that pair.
    pub pair_gouraud_ms: f64,
    /// Pixels whose RGBA differs between de-indexed and the renderer's layout.
    pub differing_pixels: usize,
}

/// One mode and tessellation with normals as f32 and as oct16.
#[derive(Clone, Debug, Serialize)]
pub struct NormalsRow {
    /// Mode.
    pub mode: String,
    /// Sphere stacks.
    pub stacks: u32,
    /// Output size, WxH.
    pub size: String,
    /// Median frame, f32 normals, ms.
    pub f32_ms: f64,
    /// Median frame, oct16 normals, ms.
    pub oct16_ms: f64,
    /// Shading RMSE against the exact sphere at the pixel centres both cover, f32 normals.
    pub f32_rmse: f64,
    /// The same, oct16 normals.
    pub oct16_rmse: f64,
    /// Largest per-channel difference between the two renders, in 8-bit steps.
    pub max_difference: u8,
    /// Pixels whose RGBA differs between the two.
    pub differing_pixels: usize,
}

/// Draws every prepared scene in turn (in `super::Rounds`), `cfg.warmup + cfg.frames` times;
/// returns the median frame time of each and its last image.
pub(super) fn interleave(
    r: &mut Renderer,
    prepared: &[Prepared],
    cfg: &BenchConfig,
) -> Result<(Vec<f64>, Vec<Vec<u8>>)> {
    let mut times = vec![Vec::new(); prepared.len()];
    let mut images = vec![Vec::new(); prepared.len()];
    let mut rounds = ashade::bench::Rounds::new(prepared.len());
    for i in 0..cfg.warmup + cfg.frames.max(1) {
        for &k in rounds.next_order() {
            let frame = r.draw(&prepared[k])?;
            if i >= cfg.warmup {
                times[k].push(ms(frame.gpu_wall));
            }
            images[k] = frame.rgba;
        }
    }
    Ok((times.into_iter().map(|t| quartiles(t).1).collect(), images))
}

fn differing(a: &[u8], b: &[u8]) -> usize {
    a.chunks_exact(4).zip(b.chunks_exact(4)).filter(|(p, q)| p != q).count()
}

/// The largest difference of any channel between two images, in 8-bit steps.
fn max_step(a: &[u8], b: &[u8]) -> u8 {
    a.iter().zip(b).map(|(p, q)| p.abs_diff(*q)).max().unwrap_or(0)
}

fn size_name(size: (u32, u32)) -> String {
    format!("{}x{}", size.0, size.1)
}

/// `base` with its object's mesh the 128-segment torus, seen from above and in front.
fn torus_scene(base: &Scene) -> Result<Scene> {
    let mut torus = base.clone();
    torus.objects[0].mesh = std::sync::Arc::new(ashade::mesh::torus(128)?);
    torus.camera.eye = glam::DVec3::new(0.0, 1.5, 3.0);
    Ok(torus)
}

/// Each OBJ file's scene at `size`, named by its file name.
fn obj_scenes(objs: &[PathBuf], size: (u32, u32)) -> Result<Vec<(String, Scene)>> {
    objs.iter()
        .map(|path| {
            let mut s = Scene::from_obj(path)?;
            s.size = size;
            let name = path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            Ok((name, s))
        })
        .collect()
}

/// The culling A/B over the sphere (256 stacks), the torus (128 segments), the cube and the
/// OBJ meshes in `objs`, at `size`, in flat and Blinn-Phong.
pub fn culling_ab(
    r: &mut Renderer,
    objs: &[PathBuf],
    size: (u32, u32),
    cfg: &BenchConfig,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<CullRow>> {
    let mut scenes: Vec<(String, Scene)> = Vec::new();
    let mut sphere = Scene::lecture_sphere(256)?;
    sphere.size = size;
    let torus = torus_scene(&sphere)?;
    let mut cube = sphere.clone();
    cube.objects[0].mesh = std::sync::Arc::new(ashade::mesh::cube());
    cube.camera.eye = glam::DVec3::new(3.0, 2.5, 4.0);
    scenes.push(("sphere, 256 stacks".into(), sphere));
    scenes.push(("torus, 128 segments".into(), torus));
    scenes.push(("cube".into(), cube));
    scenes.extend(obj_scenes(objs, size)?);
    let modes = [Preset::Flat, Preset::BlinnPhong];
    let total = scenes.len() * modes.len();
    let mut rows = Vec::new();
    for (i, (name, scene)) in scenes.iter().enumerate() {
        for (j, &mode) in modes.iter().enumerate() {
            progress(i * modes.len() + j, total, &format!("culling: {name} {mode}"));
            let mut s = scene.clone();
            s.set_preset(mode);
            // Every face drawn: the object double-sided.
            let mut two_sided = s.clone();
            two_sided.objects[0].double_sided = Some(true);
            let mut old = two_sided.clone();
            old.objects[0].mesh = std::sync::Arc::new(s.objects[0].mesh.unshared());
            let copy = PrepareOptions {
                readback: Readback::Copy,
                ..Default::default()
            };
            let before = r.prepare_with(&old, copy)?;
            let off = r.prepare(&two_sided)?;
            let on = r.prepare(&s)?;
            let c = &on.culling()[0];
            let choice = format!("{:?}: {c}", c.cull);
            let (t, images) = interleave(r, &[off, on, before], cfg)?;
            rows.push(CullRow {
                scene: name.clone(),
                triangles: s.triangle_count(),
                mode: mode.name(),
                size: size_name(size),
                choice,
                before_ms: t[2],
                off_ms: t[0],
                on_ms: t[1],
                differing_pixels: differing(&images[0], &images[1]),
            });
        }
    }
    Ok(rows)
}

/// The flat-layout A/B: the canonical sphere at each of `stacks` and `sizes`, then the torus
/// (128 segments) and the OBJ meshes in `objs` at the larger size.
pub fn flat_ab(
    r: &mut Renderer,
    stacks: &[u32],
    sizes: &[(u32, u32)],
    objs: &[PathBuf],
    cfg: &BenchConfig,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<FlatRow>> {
    let mut scenes: Vec<(String, Scene)> = Vec::new();
    for &size in sizes {
        for &n in stacks {
            scenes.push((
                format!("sphere, {n} stacks"),
                ashade::bench::scene_for(Preset::Flat, n, 1, size)?,
            ));
        }
    }
    let big = sizes.iter().copied().max_by_key(|s| s.0 * s.1).unwrap_or((1920, 1080));
    let torus = torus_scene(&ashade::bench::scene_for(Preset::Flat, 2, 1, big)?)?;
    scenes.push(("torus, 128 segments".into(), torus));
    scenes.extend(obj_scenes(objs, big)?);
    let total = scenes.len();
    let mut rows = Vec::new();
    for (i, (name, mut s)) in scenes.into_iter().enumerate() {
        let size = s.size;
        progress(i, total, &format!("flat layout: {name} {}", size_name(size)));
        s.set_preset(Preset::Flat);
        let mut old = s.clone();
        old.objects[0].mesh = std::sync::Arc::new(s.objects[0].mesh.unshared());
        let de = r.prepare(&old)?;
        let flat = r.prepare(&s)?;
        let mut g = s.clone();
        g.set_preset(Preset::Gouraud);
        let gouraud = r.prepare(&g)?;
        let vertices = [de.mesh_vertices(), flat.mesh_vertices(), gouraud.mesh_vertices()];
        let (t, images) = interleave(r, &[de, flat, gouraud], cfg)?;
        // Flat against Gouraud, the comparison the layout serves, in rounds of their own and
        // three times the frames: a few per cent is the question there.
        let pair_cfg = BenchConfig {
            frames: 3 * cfg.frames,
            ..cfg.clone()
        };
        let pair = [r.prepare(&s)?, r.prepare(&g)?];
        let (pair, _) = interleave(r, &pair, &pair_cfg)?;
        rows.push(FlatRow {
            scene: name,
            size: size_name(size),
            triangles: s.triangle_count(),
            deindexed_vertices: vertices[0],
            flat_vertices: vertices[1],
            gouraud_vertices: vertices[2],
            deindexed_ms: t[0],
            flat_ms: t[1],
            gouraud_ms: t[2],
            pair_flat_ms: pair[0],
            pair_gouraud_ms: pair[1],
            differing_pixels: differing(&images[0], &images[1]),
        });
    }
    Ok(rows)
}

/// The normal-format A/B on the canonical sphere at `size`, every untextured mode, at each
/// of `stacks`.
pub fn normals_ab(
    r: &mut Renderer,
    stacks: &[u32],
    size: (u32, u32),
    cfg: &BenchConfig,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<NormalsRow>> {
    let modes = [
        Preset::Flat,
        Preset::Gouraud,
        Preset::Phong,
        Preset::BlinnPhong,
        Preset::Gooch,
    ];
    let total = modes.len() * stacks.len();
    let mut rows = Vec::new();
    for (i, &n) in stacks.iter().enumerate() {
        for (j, &mode) in modes.iter().enumerate() {
            progress(i * modes.len() + j, total, &format!("normals: {mode} {n} stacks"));
            // Without silhouettes: the exact surface has no lines to compare against.
            let s = ashade::bench::scene_for(mode, n, 1, size)?;
            let exact = exact_supersampled(&s, 1)
                .ok_or(ashade::Error::Internal("no exact image for the bench scene".into()))?;
            let formats = [NormalFormat::F32, NormalFormat::Oct16];
            let prepared: Vec<Prepared> = formats
                .iter()
                .map(|&normals| {
                    r.prepare_with(
                        &s,
                        PrepareOptions {
                            normals,
                            ..Default::default()
                        },
                    )
                })
                .collect::<Result<_>>()?;
            let (t, images) = interleave(r, &prepared, cfg)?;
            let mut rmse = [0.0; 2];
            for (k, p) in prepared.iter().enumerate() {
                let f = r.draw_with(
                    p,
                    DrawOptions {
                        coverage: true,
                        ..Default::default()
                    },
                )?;
                rmse[k] = ashade::reference::frame_error(&f, &exact, &exact)
                    .1
                    .map_or(f64::NAN, |e| e.rmse);
            }
            let max_difference = max_step(&images[0], &images[1]);
            rows.push(NormalsRow {
                mode: mode.name(),
                stacks: n,
                size: size_name(size),
                f32_ms: t[0],
                oct16_ms: t[1],
                f32_rmse: rmse[0],
                oct16_rmse: rmse[1],
                max_difference,
                differing_pixels: differing(&images[0], &images[1]),
            });
        }
    }
    Ok(rows)
}

/// The three tables as Markdown, with the device and frame count.
pub fn ab_markdown(
    cull: &[CullRow],
    flat: &[FlatRow],
    normals: &[NormalsRow],
    device: &str,
    cfg: &BenchConfig,
) -> String {
    let mut md = format!(
        "Device: {device}. Median of {} frames per variant after {} thrown away, the variants' frames interleaved in one process (`ashade-lab ab`).\n\n",
        cfg.frames, cfg.warmup
    );
    md += "### Back-face culling\n\n*before*: every face, the mesh de-indexed, the colour copied to a readback buffer (the renderer before culling); *every face*: today's renderer with the object double-sided; *culled*: today's renderer. Differing pixels: every face against culled.\n\n| scene | triangles | mode | size | chosen | before ms | every face ms | culled ms | culled / every face | culled / before | differing pixels |\n|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|\n";
    for r in cull {
        md += &format!(
            "| {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} |\n",
            r.scene,
            r.triangles,
            r.mode,
            r.size,
            r.choice,
            r.before_ms,
            r.off_ms,
            r.on_ms,
            r.on_ms / r.off_ms,
            r.on_ms / r.before_ms,
            r.differing_pixels
        );
    }
    md += &format!(
        "\n### Flat shading: de-indexed against provoking vertices, with Gouraud\n\n*De-indexed*: the mesh with three vertices of its own per triangle, the former layout. *Flat*: the renderer's list, each triangle's first vertex its own provoking vertex carrying its face values (meshoptimizer's provoking index buffer). The three variants' frames are interleaved; *flat / Gouraud* is from a second run of just those two, with {} frames each. Differing pixels: de-indexed against flat.\n\n| scene | size | triangles | vertices de-indexed | flat | Gouraud | de-indexed ms | flat ms | Gouraud ms | flat / Gouraud | flat / de-indexed | differing pixels |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        3 * cfg.frames
    );
    for r in flat {
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.3} | {:.2} | {} |\n",
            r.scene,
            r.size,
            r.triangles,
            r.deindexed_vertices,
            r.flat_vertices,
            r.gouraud_vertices,
            r.deindexed_ms,
            r.flat_ms,
            r.gouraud_ms,
            r.pair_flat_ms / r.pair_gouraud_ms,
            r.flat_ms / r.deindexed_ms,
            r.differing_pixels
        );
    }
    md += "\n### Vertex normals: three floats against octahedral 2×16 bits\n\nA normal takes 12 bytes as f32 and 4 as oct16. Shading RMSE: against the exact sphere at the pixel centres both cover, in [0, 1] (the 8-bit floor is about 0.0011).\n\n| mode | stacks | size | f32 ms | oct16 ms | oct16 / f32 | RMSE f32 | RMSE oct16 | max difference | differing pixels |\n|---|---:|---|---:|---:|---:|---:|---:|---:|---:|\n";
    for r in normals {
        md += &format!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.5} | {:.5} | {}/255 | {} |\n",
            r.mode,
            r.stacks,
            r.size,
            r.f32_ms,
            r.oct16_ms,
            r.oct16_ms / r.f32_ms,
            r.f32_rmse,
            r.oct16_rmse,
            r.max_difference,
            r.differing_pixels
        );
    }
    md
}
