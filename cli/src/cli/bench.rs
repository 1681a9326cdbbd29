//! `ashade bench`: every mode's frame time and error against the exact sphere, over
//! tessellation, MSAA and output size (`--quick`: a subset), as CSV, Markdown and a plot;
//! `--shadows`: the shadow maps' rows instead.

use anyhow::Context as _;
use ashade::bench::{self, BenchConfig};
use ashade::Renderer;

use super::args::BenchArgs;
use super::progress::Progress;
use super::render::renderer_desc;

/// `ashade bench`: the full run or `--quick`.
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
    let mut r = Renderer::new(&renderer_desc(args.device.as_deref(), args.validation))?;
    let device = r.device().info().name.clone();
    if args.shadows {
        let started = std::time::Instant::now();
        let reporter = Progress::new(false);
        let mut progress = |done: usize, total: usize, what: &str| reporter.update(done, total, what);
        let frames = (args.frames.unwrap_or(7).max(1), 2);
        let rows = bench::shadows::rows(&mut r, (512, 512), frames, &mut progress)?;
        bench::write_rows(&args.out.join("shadows.csv"), &rows)?;
        let table = bench::shadows::markdown(&rows, &device);
        let md = args.out.join("shadows.md");
        std::fs::write(&md, &table).with_context(|| format!("writing {}", md.display()))?;
        say!(
            "{} configurations in {:.0} s on {device}; wrote {}",
            rows.len(),
            started.elapsed().as_secs_f64(),
            md.display()
        );
        print!("{table}");
        return Ok(());
    }
    let reporter = Progress::new(false);
    let started = std::time::Instant::now();
    let mut progress = |done: usize, total: usize, what: &str| reporter.update(done, total, what);
    let rows = bench::run(&mut r, &cfg, &mut progress, &mut |line| eprintln!("skipped: {line}"))?;
    reporter.finish();
    let orders = bench::convergence(&rows);
    bench::write_csv(&args.out.join("bench.csv"), &rows)?;
    bench::write_markdown(&args.out.join("bench.md"), &rows, &orders, &device)?;
    for &(w, h) in &cfg.sizes {
        let path = args.out.join(format!("bench-{w}x{h}.svg"));
        if let Err(e) = bench::plot(&path, &rows, (w, h), &device) {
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
