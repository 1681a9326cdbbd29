//! `ashade-lab`: the tools that develop and validate ashade, kept out of the product. Each
//! subcommand measures one question and writes its table (and CSV) under `--out`; the
//! committed runs live in `docs/bench/`, beside the command that made them.

mod ab;
mod budget;
mod extremes;
mod fit;
mod generate;
mod glb;
mod lod_fit;
mod lod_model;
mod mesh_order;
mod png;
mod shadow_fit;
mod soak;
mod views;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use ashade::bench::BenchConfig;
use ashade::shading::Preset;
use ashade::{Renderer, RendererDesc};
use clap::{Parser, Subcommand};

/// Milliseconds of a duration.
pub(crate) fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

#[derive(Parser)]
#[command(name = "ashade-lab", about = "The tools that develop and validate ashade")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Folder for the outputs.
    #[arg(short, long, global = true, default_value = "lab-out")]
    out: PathBuf,
    /// Timed frames per variant (default 15).
    #[arg(long, global = true)]
    frames: Option<usize>,
    /// Vulkan device: an index or a name substring.
    #[arg(long, global = true)]
    device: Option<String>,
}

#[derive(Subcommand)]
enum Command {
    /// A/B runs, each pair's frames interleaved: culling on and off (the solids and these
    /// OBJ meshes), flat de-indexed against provoking vertices with Gouraud beside it, normals
    /// as f32 against oct16 (writes ab.md and ab-*.csv).
    Ab {
        /// OBJ meshes to add to the culling and flat runs.
        objs: Vec<PathBuf>,
        /// Only the flat-layout run (writes ab-flat.md and ab-flat.csv).
        #[arg(long)]
        flat_only: bool,
    },
    /// Each OBJ in file order against reordered for the vertex cache (writes mesh-order.md).
    MeshOrder {
        /// The OBJ meshes.
        #[arg(required = true)]
        objs: Vec<PathBuf>,
    },
    /// Encode time and size of the PNG settings on a 1920x1080 render (writes png.md).
    Png,
    /// Draw N frames of one scene, reporting resident memory; fails if it grows by more than
    /// 16 MiB after the first 100.
    Soak {
        /// Frames to draw.
        frames: usize,
    },
    /// The precision report: the largest error against the f64 reference as parameters go to
    /// extremes (writes extremes.md).
    Extremes,
    /// The sphere and the torus in every mode at 3 sizes and 3 distances, against the exact
    /// surface (writes views.csv, what the error model's outline terms are fitted to).
    Views,
    /// Every level of detail of the calibration meshes against their full mesh (writes
    /// lod.csv, what the level-of-detail model is fitted to).
    LodFit {
        /// Other meshes (teapot, fandisk, spot, bunny): to see how the model carries over to
        /// meshes it was not fitted on (a lod-heldout.csv beside bench.csv is reported by fit).
        #[arg(long, value_delimiter = ',')]
        meshes: Option<Vec<String>>,
    },
    /// The error budget over a grid of cases: the chosen configuration's measured error
    /// against its budget, its time against the cheapest that meets it (writes budget.md).
    Budget {
        /// Only these meshes (sphere, torus, spot, bunny).
        #[arg(long, value_delimiter = ',')]
        meshes: Option<Vec<String>>,
    },
    /// Write a scene's first object (a file, or with --sphere the N-stack sphere) as a GLB
    /// and, with --obj, as an OBJ: the glTF pictures' assets and the load benchmark's meshes.
    Export {
        /// The scene, OBJ or glTF to export.
        input: Option<PathBuf>,
        /// Export the canonical sphere at this many stacks instead.
        #[arg(long)]
        sphere: Option<u32>,
        /// The GLB to write.
        #[arg(long)]
        glb: Option<PathBuf>,
        /// The OBJ to write (positions, normals, texture coordinates, faces).
        #[arg(long)]
        obj: Option<PathBuf>,
        /// Turn the camera this many degrees about the target (around its up axis) first.
        #[arg(long, default_value_t = 0.0)]
        orbit: f64,
        /// A JSON object whose top-level keys replace the GLB's (its materials, cameras,
        /// nodes, scenes, lights): how the conformance assets get what ashade cannot export.
        #[arg(long, value_name = "JSON")]
        merge: Option<PathBuf>,
    },
    /// Load one file (needs no device) and print the time it took and this process's peak
    /// resident memory, for `docs/bench/gltf.md`.
    Load {
        /// The file.
        file: PathBuf,
    },
    /// Redraw the plots of a bench run (DIR/bench.csv) as SVG, into --out (needs no device).
    Plot {
        /// The folder of the bench run.
        dir: PathBuf,
        /// The device named in the captions.
        #[arg(long, default_value = "llvmpipe (LLVM 15.0.6, 256 bits)")]
        caption_device: String,
    },
    /// Fit the budget's models to DIR's bench.csv, views.csv and lod.csv (needs no device):
    /// writes error-model.md to --out and, with --rust, the constants the product compiles in.
    Fit {
        /// The folder of the bench runs (docs/bench).
        dir: PathBuf,
        /// Also write the constants as Rust here (src/budget/fitted.rs).
        #[arg(long)]
        rust: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ashade-lab: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// A progress bar on stderr, `(done, total, what)` as the measurements report it.
fn progress_bar() -> (indicatif::ProgressBar, impl FnMut(usize, usize, &str)) {
    let bar = indicatif::ProgressBar::new(1);
    let style = indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {elapsed} {msg}")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    let b = bar.clone();
    (bar, move |done, total, what: &str| {
        b.set_length(total as u64);
        b.set_position(done as u64);
        b.set_message(what.to_string());
    })
}

fn run(cli: &Cli) -> anyhow::Result<()> {
    std::fs::create_dir_all(&cli.out).with_context(|| format!("creating {}", cli.out.display()))?;
    let write = |name: &str, text: &str| -> anyhow::Result<()> {
        let path = cli.out.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
    };
    match &cli.command {
        Command::Fit { dir, rust } => return fit_command(dir, rust.as_deref(), &write),
        Command::Export {
            input,
            sphere,
            glb,
            obj,
            orbit,
            merge,
        } => {
            let mut scene = match (input, sphere) {
                (_, Some(n)) => ashade::Scene::lecture_sphere(*n)?,
                (Some(p), None) => ashade::Scene::open(p, false)?,
                (None, None) => anyhow::bail!("export: give a file or --sphere N"),
            };
            let c = scene.camera;
            let turn = glam::DQuat::from_axis_angle(c.up.normalize(), orbit.to_radians());
            scene.camera.eye = c.target + turn * (c.eye - c.target);
            if let Some(p) = glb {
                let merge = match merge {
                    Some(m) => {
                        let text = std::fs::read_to_string(m).with_context(|| format!("reading {}", m.display()))?;
                        Some(serde_json::from_str(&text).with_context(|| format!("parsing {}", m.display()))?)
                    }
                    None => None,
                };
                glb::write_glb(&scene, p, merge)?;
            }
            if let Some(p) = obj {
                glb::write_obj(&scene, p)?;
            }
            return Ok(());
        }
        Command::Load { file } => {
            let started = std::time::Instant::now();
            let scene = ashade::Scene::open(file, false)?;
            let took = started.elapsed();
            println!(
                "{}: {} triangles, loaded in {:.1} ms, peak resident {:.1} MiB",
                file.display(),
                scene.triangle_count(),
                ms(took),
                glb::peak_mib()?
            );
            return Ok(());
        }
        Command::Plot { dir, caption_device } => {
            let rows: Vec<ashade::bench::BenchRow> = read_rows(&dir.join("bench.csv"))?;
            let mut sizes: Vec<(u32, u32)> = rows.iter().map(|r| (r.width, r.height)).collect();
            sizes.sort();
            sizes.dedup();
            for (w, h) in sizes {
                ashade::bench::plot(
                    &cli.out.join(format!("bench-{w}x{h}.svg")),
                    &rows,
                    (w, h),
                    caption_device,
                )?;
            }
            return Ok(());
        }
        _ => {}
    }
    let mut cfg = BenchConfig::full();
    if let Some(n) = cli.frames {
        cfg.frames = n.max(1);
    }
    let mut desc = RendererDesc::from_env();
    if let Some(d) = &cli.device {
        desc.device = ashade::vk::DeviceSelector::parse(d);
    }
    let mut renderer = Renderer::new(&desc)?;
    let device = renderer.device().info().name.clone();
    let r = &mut renderer;
    let (bar, mut progress) = progress_bar();
    let rows = |name: &str, rows: &dyn Fn(&Path) -> ashade::Result<()>| -> anyhow::Result<()> {
        Ok(rows(&cli.out.join(name))?)
    };
    match &cli.command {
        Command::Ab { objs, flat_only: true } => {
            let flat = ab::flat_ab(r, &[64, 256], &[(512, 512), (1920, 1080)], objs, &cfg, &mut progress)?;
            bar.finish_and_clear();
            rows("ab-flat.csv", &|p| ashade::bench::write_rows(p, &flat))?;
            let md = ab::ab_markdown(&[], &flat, &[], &device, &cfg);
            write("ab-flat.md", &md)?;
            println!("{md}");
        }
        Command::Ab { objs, .. } => {
            let cull = ab::culling_ab(r, objs, (1920, 1080), &cfg, &mut progress)?;
            let flat = ab::flat_ab(r, &[64, 256], &[(512, 512), (1920, 1080)], objs, &cfg, &mut progress)?;
            let normals = ab::normals_ab(r, &[16, 64, 256], (512, 512), &cfg, &mut progress)?;
            bar.finish_and_clear();
            rows("ab-culling.csv", &|p| ashade::bench::write_rows(p, &cull))?;
            rows("ab-flat.csv", &|p| ashade::bench::write_rows(p, &flat))?;
            rows("ab-normals.csv", &|p| ashade::bench::write_rows(p, &normals))?;
            let md = ab::ab_markdown(&cull, &flat, &normals, &device, &cfg);
            write("ab.md", &md)?;
            println!("{md}");
        }
        Command::MeshOrder { objs } => {
            let rows_ = mesh_order::mesh_order(r, objs, (1920, 1080), &cfg, &mut progress)?;
            bar.finish_and_clear();
            rows("mesh-order.csv", &|p| ashade::bench::write_rows(p, &rows_))?;
            let md = mesh_order::mesh_order_markdown(&rows_, &device, cfg.frames);
            write("mesh-order.md", &md)?;
            println!("{md}");
        }
        Command::Png => {
            let scene = ashade::bench::scene_for(Preset::BlinnPhong, 256, 1, (1920, 1080))?;
            let rows_ = png::png_settings(&r.render(&scene)?, cfg.frames)?;
            let md = png::png_markdown(&rows_, "The canonical sphere, 256 stacks, Blinn-Phong, 1920x1080 RGB");
            write("png.md", &md)?;
            println!("{md}");
        }
        Command::Soak { frames } => {
            let s = soak::soak(r, *frames, &mut |i, rss| {
                println!("frame {i:>6}: resident {rss:.1} MiB")
            })?;
            println!(
                "after frame 100: {:.1} MiB; peak over {frames} frames: {:.1} MiB",
                s.settled, s.peak
            );
        }
        Command::Extremes => {
            let md = extremes::extremes_markdown(&extremes::extremes(r)?, &device);
            write("extremes.md", &md)?;
            println!("{md}");
        }
        Command::Views => {
            let rows_ = views::solid_views(r, &mut progress)?;
            bar.finish_and_clear();
            rows("views.csv", &|p| ashade::bench::write_rows(p, &rows_))?;
            println!("wrote views.csv ({} configurations measured)", rows_.len());
        }
        Command::LodFit { meshes } => {
            cfg.frames = 1;
            let meshes: Vec<&str> = match meshes {
                Some(m) => m.iter().map(String::as_str).collect(),
                None => lod_fit::CALIBRATION_MESHES.to_vec(),
            };
            let rows_ = lod_fit::lod_calibration(r, &cfg, &meshes, &mut progress)?;
            bar.finish_and_clear();
            rows("lod.csv", &|p| ashade::bench::write_rows(p, &rows_))?;
            println!("wrote lod.csv ({} levels measured)", rows_.len());
        }
        Command::Budget { meshes } => {
            cfg.frames = cli.frames.unwrap_or(5).max(1);
            let meshes: Vec<&str> = match meshes {
                Some(m) => m.iter().map(String::as_str).collect(),
                None => budget::BUDGET_MESHES.to_vec(),
            };
            let rows_ = budget::budget_grid(r, &cfg, &meshes, &mut progress)?;
            bar.finish_and_clear();
            rows("budget.csv", &|p| ashade::bench::write_rows(p, &rows_))?;
            let md = budget::budget_markdown(&rows_, &device);
            write("budget.md", &md)?;
            println!("{}", md.lines().take(6).collect::<Vec<_>>().join("\n"));
        }
        Command::Fit { .. } | Command::Plot { .. } | Command::Export { .. } | Command::Load { .. } => {
            unreachable!("handled before a device is made")
        }
    }
    Ok(())
}

/// The rows of a CSV, with the file named in any error.
pub(crate) fn read_rows<T: serde::de::DeserializeOwned>(path: &Path) -> anyhow::Result<Vec<T>> {
    let mut reader = csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    reader
        .deserialize()
        .collect::<Result<_, _>>()
        .with_context(|| format!("{}: not a CSV of the expected columns", path.display()))
}

/// The models fitted to `dir`'s runs.
pub(crate) struct Fitted {
    model: ashade::budget::ErrorModel,
    lods: Vec<ashade::budget::LodModel>,
    cost: ashade::budget::CostModel,
    shadows: Vec<ashade::budget::ShadowKernel>,
    shadow_cost: ashade::budget::ShadowCost,
}

/// The models fitted to `dir`'s runs (bench.csv, views.csv, lod.csv, shadows.csv).
pub(crate) fn fitted(dir: &Path) -> anyhow::Result<Fitted> {
    let bench: Vec<ashade::bench::BenchRow> = read_rows(&dir.join("bench.csv"))?;
    let views: Vec<views::ViewRow> = read_rows(&dir.join("views.csv"))?;
    let lod: Vec<lod_fit::LodRow> = read_rows(&dir.join("lod.csv"))?;
    let model = fit::error_model(&bench, &views);
    if model.modes.is_empty() {
        anyhow::bail!(
            "{}: no mode could be fitted (a bench.csv from `ashade bench`?)",
            dir.display()
        );
    }
    let lods = lod_model::lod_models(&lod, &model);
    let shadow_rows: Vec<ashade::bench::shadows::ShadowRow> = read_rows(&dir.join("shadows.csv"))?;
    let shadows = shadow_fit::shadow_model(&shadow_rows);
    if shadows.len() != ashade::budget::SHADOW_KERNELS.len() {
        anyhow::bail!(
            "{}: not every PCF kernel could be fitted (a shadows.csv from `ashade bench --shadows`?)",
            dir.join("shadows.csv").display()
        );
    }
    Ok(Fitted {
        cost: generate::cost_model(&bench),
        model,
        lods,
        shadow_cost: shadow_fit::shadow_cost(&shadow_rows),
        shadows,
    })
}

fn fit_command(
    dir: &Path,
    rust: Option<&Path>,
    write: &dyn Fn(&str, &str) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let f = fitted(dir)?;
    let (model, lods) = (&f.model, &f.lods);
    let bench: Vec<ashade::bench::BenchRow> = read_rows(&dir.join("bench.csv"))?;
    let views: Vec<views::ViewRow> = read_rows(&dir.join("views.csv"))?;
    let lod: Vec<lod_fit::LodRow> = read_rows(&dir.join("lod.csv"))?;
    let name = |f: &str| dir.join(f).display().to_string();
    let mut md = fit::error_model_markdown(model, &bench, &views, (&name("bench.csv"), &name("views.csv")));
    let held_csv = dir.join("lod-heldout.csv");
    let held: Option<Vec<lod_fit::LodRow>> = if held_csv.exists() {
        Some(read_rows(&held_csv)?)
    } else {
        None
    };
    let held_name = name("lod-heldout.csv");
    let held_out = held.as_deref().map(|rows| (rows, held_name.as_str()));
    md += &lod_model::lod_model_markdown(lods, model, &lod, &name("lod.csv"), held_out);
    let shadow_rows: Vec<ashade::bench::shadows::ShadowRow> = read_rows(&dir.join("shadows.csv"))?;
    md += &shadow_fit::shadow_markdown(&f.shadows, &f.shadow_cost, &shadow_rows, &name("shadows.csv"));
    write("error-model.md", &md)?;
    if let Some(path) = rust {
        let sources = format!("{}, views.csv, lod.csv and shadows.csv", name("bench.csv"));
        std::fs::write(path, generate::fitted_rs(&f, &sources))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    println!("{md}");
    Ok(())
}

/// A renderer with the validation layer on, for the lab's tests; panics without a device, so
/// a test never passes by finding nothing to test.
#[cfg(test)]
pub(crate) fn test_renderer() -> Renderer {
    let desc = RendererDesc {
        validation: true,
        ..RendererDesc::from_env()
    };
    Renderer::new(&desc).unwrap_or_else(|e| panic!("no Vulkan renderer for the test: {e} (run `make test`)"))
}
