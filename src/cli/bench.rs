//! `ashade bench` and its variants: the full run, --quick, --ab, --png, --mesh-order,
//! --extremes, --soak.

use anyhow::Context as _;
use ashade::bench::{self, BenchConfig};
use ashade::shading::Preset;
use ashade::Renderer;

use super::args::BenchArgs;
use super::progress::Progress;
use super::render::renderer_desc;

/// `ashade bench`: one of its variants, by the options given.
pub fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    let mut cfg = if args.quick {
        BenchConfig::quick()
    } else {
        BenchConfig::full()
    };
    if let Some(n) = args.frames {
        cfg.frames = n.max(1);
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    if let Some(csv) = &args.fit {
        return fit(args, csv);
    }
    let mut renderer = Renderer::new(&renderer_desc(args.device.as_deref(), args.validation))?;
    let device = renderer.device().info().name.clone();
    let reporter = Progress::new(false);
    let mut progress = |done: usize, total: usize, what: &str| reporter.update(done, total, what);
    let write = |name: &str, md: &str| -> anyhow::Result<()> {
        std::fs::write(args.out.join(name), md).with_context(|| format!("writing {name}"))
    };
    let r = &mut renderer;
    if let Some(frames) = args.soak {
        let s = bench::soak(r, frames, &mut |i, rss| say!("frame {i:>6}: resident {rss:.1} MiB"))?;
        say!(
            "after frame 100: {:.1} MiB; peak over {frames} frames: {:.1} MiB",
            s.settled,
            s.peak
        );
    } else if args.extremes {
        let md = bench::extremes_markdown(&bench::extremes(r)?, &device);
        write("extremes.md", &md)?;
        say!("{md}");
    } else if let Some(objs) = &args.ab {
        let cull = bench::culling_ab(r, objs, (1920, 1080), &cfg, &mut progress)?;
        let flat = bench::flat_ab(r, &[64, 256], &[(512, 512), (1920, 1080)], objs, &cfg, &mut progress)?;
        let normals = bench::normals_ab(r, &[16, 64, 256], (512, 512), &cfg, &mut progress)?;
        let order = bench::grid_order(r, &[64, 256], &[(512, 512), (1920, 1080)], &cfg, &mut progress)?;
        reporter.finish();
        bench::write_rows(&args.out.join("ab-culling.csv"), &cull)?;
        bench::write_rows(&args.out.join("ab-flat.csv"), &flat)?;
        bench::write_rows(&args.out.join("ab-normals.csv"), &normals)?;
        bench::write_rows(&args.out.join("ab-order.csv"), &order)?;
        let mut md = bench::ab_markdown(&cull, &flat, &normals, &device, &cfg);
        md += "\n### Vertex order of the procedural solids: row by row against tiles\n\n\
               *File order*: the quads row by row, as the solids were built before; *reordered*: \
               in 8 × 8 tiles, vertices numbered by first use (the default).\n\n";
        md += bench::mesh_order_markdown(&order, &device, cfg.frames)
            .split_once("\n\n")
            .map_or("", |(_, t)| t);
        write("ab.md", &md)?;
        say!("{md}");
    } else if args.budget {
        cfg.frames = args.frames.unwrap_or(5).max(1);
        let meshes: Vec<&str> = match &args.budget_meshes {
            Some(m) => m.iter().map(String::as_str).collect(),
            None => bench::BUDGET_MESHES.to_vec(),
        };
        let rows = bench::budget_grid(r, &cfg, &meshes, &mut progress)?;
        reporter.finish();
        bench::write_rows(&args.out.join("budget.csv"), &rows)?;
        let md = bench::budget_markdown(&rows, &device);
        write("budget.md", &md)?;
        say!("{}", md.lines().take(6).collect::<Vec<_>>().join("\n"));
    } else if args.views {
        let rows = bench::solid_views(r, &mut progress)?;
        reporter.finish();
        let path = args.out.join("views.csv");
        bench::write_rows(&path, &rows)?;
        say!("wrote {} ({} configurations measured)", path.display(), rows.len());
    } else if args.lod_fit {
        cfg.frames = 1;
        let meshes: Vec<&str> = match &args.lod_meshes {
            Some(m) => m.iter().map(String::as_str).collect(),
            None => bench::CALIBRATION_MESHES.to_vec(),
        };
        let rows = bench::lod_calibration(r, &cfg, &meshes, &mut progress)?;
        reporter.finish();
        bench::write_rows(&args.out.join("lod.csv"), &rows)?;
        say!(
            "wrote {} ({} levels measured)",
            args.out.join("lod.csv").display(),
            rows.len()
        );
    } else if args.png {
        let scene = bench::scene_for(Preset::BlinnPhong, 256, 1, (1920, 1080))?;
        let rows = bench::png_settings(&r.render(&scene)?, cfg.frames)?;
        let md = bench::png_markdown(&rows, "The canonical sphere, 256 stacks, Blinn-Phong, 1920x1080 RGB");
        write("png.md", &md)?;
        say!("{md}");
    } else if !args.mesh_order.is_empty() {
        let rows = bench::mesh_order(r, &args.mesh_order, (1920, 1080), &cfg, &mut progress)?;
        bench::write_rows(&args.out.join("mesh-order.csv"), &rows)?;
        let md = bench::mesh_order_markdown(&rows, &device, cfg.frames);
        write("mesh-order.md", &md)?;
        say!("{md}");
    } else {
        full(args, r, &cfg, &device, &reporter)?;
    }
    Ok(())
}

/// `--fit CSV`: the error model of a bench run, without a device.
fn fit(args: &BenchArgs, csv: &std::path::Path) -> anyhow::Result<()> {
    let rows: Vec<bench::BenchRow> = read_rows(csv)?;
    // The views of `ashade bench --views`, where it left them beside the bench.csv.
    let views_csv = csv.with_file_name("views.csv");
    let views: Vec<bench::ViewRow> = if views_csv.exists() {
        read_rows(&views_csv)?
    } else {
        eprintln!(
            "warning: no {} beside it (`ashade bench --views`): fitting to the bench's one view alone",
            views_csv.display()
        );
        Vec::new()
    };
    let model = bench::ErrorModel::fit(&rows, &views);
    if model.modes.is_empty() {
        anyhow::bail!(
            "{}: no mode could be fitted (a bench.csv from `ashade bench`?)",
            csv.display()
        );
    }
    let sources = (csv.display().to_string(), views_csv.display().to_string());
    let mut md = bench::error_model_markdown(&model, &rows, &views, (&sources.0, &sources.1));
    // The level-of-detail calibration, where `ashade bench --lod-fit` left one beside it.
    let lod_csv = csv.with_file_name("lod.csv");
    if lod_csv.exists() {
        let lod_rows: Vec<bench::LodRow> = read_rows(&lod_csv)?;
        let lods = bench::LodModel::fit(&lod_rows, &model);
        // Meshes the model was not fitted on (`--lod-fit --lod-meshes`), where measured.
        let held_csv = csv.with_file_name("lod-heldout.csv");
        let held: Option<Vec<bench::LodRow>> = if held_csv.exists() {
            Some(read_rows(&held_csv)?)
        } else {
            None
        };
        let held_source = held_csv.display().to_string();
        let held_out = held.as_deref().map(|rows| (rows, held_source.as_str()));
        md += &bench::lod_model_markdown(&lods, &model, &lod_rows, &lod_csv.display().to_string(), held_out);
    }
    std::fs::write(args.out.join("error-model.md"), &md)?;
    say!("{md}");
    Ok(())
}

/// The full bench (or `--quick`): every configuration, the tables, the error model, the plots.
fn full(
    args: &BenchArgs,
    r: &mut Renderer,
    cfg: &BenchConfig,
    device: &str,
    reporter: &Progress,
) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let mut progress = |done: usize, total: usize, what: &str| reporter.update(done, total, what);
    let rows = bench::run(r, cfg, &mut progress, &mut |line| eprintln!("skipped: {line}"))?;
    reporter.finish();
    let orders = bench::convergence(&rows);
    bench::write_csv(&args.out.join("bench.csv"), &rows)?;
    bench::write_markdown(&args.out.join("bench.md"), &rows, &orders, device)?;
    // The committed views (`ashade bench --views`) stand in for this device's.
    let views = ashade::budget::committed_views();
    let model = bench::ErrorModel::fit(&rows, views);
    let source = format!("{}/bench.csv", args.out.display());
    std::fs::write(
        args.out.join("error-model.md"),
        bench::error_model_markdown(&model, &rows, views, (&source, "docs/bench/views.csv")),
    )?;
    for &(w, h) in &cfg.sizes {
        let path = args.out.join(format!("bench-{w}x{h}.png"));
        if let Err(e) = bench::plot(&path, &rows, (w, h), device) {
            eprintln!("warning: no plot for {w}x{h}: {e}");
        }
    }
    say!(
        "{} configurations in {:.0} s on {device}; wrote {}/bench.csv, bench.md and the plots",
        rows.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    for o in &orders {
        say!(
            "convergence order of {} at {}x{}: {:.2}",
            o.mode,
            o.width,
            o.height,
            o.order
        );
    }
    Ok(())
}

/// The rows of a bench.csv, with the file named in any error.
fn read_rows<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> anyhow::Result<Vec<T>> {
    let mut reader = csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    reader
        .deserialize()
        .collect::<Result<_, _>>()
        .map_err(|e| ashade::Error::Scene {
            path: Some(path.to_path_buf()),
            message: format!("not a CSV from `ashade bench`: {e}"),
        })
        .map_err(Into::into)
}
