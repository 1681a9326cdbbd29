//! The `ashade` command line: parses arguments, calls the library, prints one line.
//!
//! Exit codes: 0 success; 2 bad usage or bad input (a file, a value); 1 a device or system
//! failure.

#![deny(unsafe_code)]
#![warn(clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use ashade::shading::{Interpolation, Model, Preset};
use ashade::vk::DeviceSelector;
use ashade::{Renderer, RendererDesc, Scene};
use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "ashade",
    version,
    about = "Offscreen Vulkan renderer for the classic shading models (flat, Gouraud, Phong, Blinn-Phong, textured, Gooch)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file, an OBJ, or the built-in canonical sphere to a PNG.
    Render(RenderArgs),
    /// List the Vulkan devices and whether each can be used.
    Devices(DeviceArgs),
    /// Compare two PNGs: max, RMSE, PSNR, FLIP mean; exit 3 when past a threshold.
    Compare(CompareArgs),
    /// Measure time and error of every mode over tessellation, MSAA and output size against
    /// the exact sphere; writes bench.csv, bench.md and bench-<size>.png.
    Bench(BenchArgs),
}

#[derive(Args)]
struct BenchArgs {
    /// A subset that finishes in a couple of minutes on lavapipe (512x512; 4, 16, 64, 256
    /// stacks; 1 and 4 samples).
    #[arg(long)]
    quick: bool,
    /// Folder for the outputs.
    #[arg(short, long, default_value = "bench")]
    out: PathBuf,
    /// Timed frames per configuration (default 15, quick 7).
    #[arg(long)]
    frames: Option<usize>,
    /// Instead: time each OBJ here in file order and reordered for the vertex cache, at
    /// 1920x1080 (writes mesh-order.csv and .md).
    #[arg(long, value_name = "OBJ", num_args = 1..)]
    mesh_order: Vec<PathBuf>,
    /// Instead: draw N frames of the canonical scene and report resident memory every 100
    /// frames; exits 1 if it grew by more than 16 MiB after the first 100.
    #[arg(long, value_name = "FRAMES", conflicts_with_all = ["mesh_order", "extremes"])]
    soak: Option<usize>,
    /// Instead: the precision report — max error against the f64 reference as the Phong
    /// exponent, light angle, distance from the origin and far/near ratio go to extremes
    /// (writes extremes.md).
    #[arg(long, conflicts_with = "mesh_order")]
    extremes: bool,
    /// Instead: the A/B runs, each pair's frames interleaved — every face against back faces
    /// culled (the sphere, torus, cube and these OBJ meshes, 1920x1080), and flat de-indexed
    /// against indexed with Gouraud beside it (64 and 256 stacks, 512x512 and 1920x1080), and
    /// normals as f32 against oct16 with their error (512x512); writes ab.md and
    /// ab-culling.csv, ab-flat.csv, ab-normals.csv.
    #[arg(long, value_name = "OBJ", num_args = 0.., conflicts_with_all = ["mesh_order", "extremes"])]
    ab: Option<Vec<PathBuf>>,
    /// Instead: encode time and size of the PNG settings on a 1920x1080 render (writes png.md).
    #[arg(long, conflicts_with_all = ["mesh_order", "extremes", "ab"])]
    png: bool,
    /// Vulkan device: an index or a name substring.
    #[arg(long)]
    device: Option<String>,
    /// Turn on the validation layer (slows every frame; off by default here).
    #[arg(long)]
    validation: bool,
}

#[derive(Args)]
struct CompareArgs {
    /// The image under test.
    actual: PathBuf,
    /// The reference image.
    expected: PathBuf,
    /// Largest per-channel difference allowed, in 8-bit steps, after the position deviation;
    /// past it (any pixel) the command exits 3.
    #[arg(long, value_name = "STEPS")]
    threshold: Option<u8>,
    /// With --threshold: how many pixels a feature may move (VK-GL-CTS position deviation).
    #[arg(long, default_value_t = 1, value_name = "PX")]
    deviation: u32,
    /// Largest FLIP mean allowed; past it the command exits 3.
    #[arg(long, value_name = "MEAN")]
    flip: Option<f64>,
    /// Write the difference image (failed pixels red) here.
    #[arg(long, value_name = "PNG")]
    diff: Option<PathBuf>,
}

#[derive(Args)]
struct DeviceArgs {
    /// Turn on the Vulkan validation layer (also ASHADE_VALIDATION=1).
    #[arg(long)]
    validation: bool,
}

#[derive(Args)]
struct RenderArgs {
    /// A scene file (.toml) or a mesh (.obj, framed automatically). Without it: the built-in
    /// canonical scene (unit sphere, 64 stacks, 512x512).
    scene: Option<PathBuf>,
    /// Where to write the PNG (default ashade.png); with --turntable a pattern with one {} or
    /// {:0N} for the frame number (default frame-{:04}.png).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Render N frames with the camera orbiting the target about its up axis.
    #[arg(long, value_name = "N")]
    turntable: Option<u32>,
    /// Render the frames A..B (B excluded) of the scene's animation (objects' `spin`), with
    /// --turntable also orbiting the camera (period N); -o then takes a frame pattern.
    #[arg(long, value_name = "A..B", value_parser = parse_range)]
    frames: Option<(u32, u32)>,
    /// With --turntable or --frames: render only every n-th frame, starting at the i-th (for
    /// array jobs).
    #[arg(long, value_name = "i/n")]
    shard: Option<String>,
    /// No progress output.
    #[arg(short, long)]
    quiet: bool,
    /// With --turntable or --frames: render, read back and encode each frame before the next
    /// (no frames in flight, no encoding workers) — to compare with the default pipeline.
    #[arg(long)]
    serial: bool,
    /// Output size as WIDTHxHEIGHT (default: the scene's, 512x512 for OBJ files).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Shading preset for every object: flat, gouraud, phong, blinn-phong, textured, gooch
    /// (default: the scene's; flat for OBJ files).
    #[arg(long)]
    mode: Option<Preset>,
    /// Where lighting is evaluated, overriding the mode's: face, vertex or pixel.
    #[arg(long)]
    interpolation: Option<Interpolation>,
    /// Lighting model, overriding the mode's: lambert, phong, blinn-phong, gooch, lecture.
    #[arg(long)]
    model: Option<Model>,
    /// Draw silhouette edges ((e·n0)(e·n1) <= 0) over any mode.
    #[arg(long, conflicts_with = "no_silhouettes")]
    silhouettes: bool,
    /// Draw no silhouette edges, even in gooch mode.
    #[arg(long)]
    no_silhouettes: bool,
    /// Silhouette line width in pixels.
    #[arg(long, value_name = "PX")]
    silhouette_width: Option<f32>,
    /// Background colour as R,G,B in [0, 1] (default: the scene's; black).
    #[arg(long, value_parser = parse_rgb, value_name = "R,G,B")]
    background: Option<[f32; 3]>,
    /// Stacks of every procedural sphere (slices are twice this).
    #[arg(long, value_name = "N")]
    tessellation: Option<u32>,
    /// Samples per pixel (MSAA): 1, 2, 4 or 8, as the device allows.
    #[arg(long, value_name = "N")]
    samples: Option<u32>,
    /// Encode the output as sRGB; off by default, so pixels hold round(255 clamp(c, 0, 1)).
    #[arg(long)]
    srgb: bool,
    /// Vulkan device: an index or a name substring (see `ashade devices`).
    #[arg(long)]
    device: Option<String>,
    /// Turn on the Vulkan validation layer (also ASHADE_VALIDATION=1).
    #[arg(long)]
    validation: bool,
    /// Let a scene, OBJ or MTL name files outside its own folder.
    #[arg(long)]
    allow_outside_paths: bool,
    /// Print the render plan — pipelines, vertex layouts, buffers and their sizes, memory in
    /// total, what each object culls and why — instead of rendering.
    #[arg(long)]
    explain: bool,
    /// PNG compression: fast (default), default or best; see docs/bench/README.md for the time
    /// and size of each.
    #[arg(long, value_name = "LEVEL", default_value = "fast")]
    png_compression: ashade::PngCompression,
    /// Vertex normals as f32 (default) or oct16 (octahedral, 2x16 bits: 8 bytes less per
    /// vertex; within 1/255 of f32 on the canonical sphere, see docs/bench/ab.md).
    #[arg(long, value_name = "FORMAT", default_value = "f32")]
    normals: ashade::NormalFormat,
    /// Print how long each stage took, one line each: instance, device, pipelines, mesh build,
    /// adjacency, upload, first frame on the device, readback, encode, write.
    #[arg(long)]
    timings: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?} is not WIDTHxHEIGHT"))?;
    let n = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("{v:?} in {s:?} is not a whole number of pixels"))
    };
    let (w, h) = (n(w)?, n(h)?);
    if w == 0 || h == 0 {
        return Err(format!("{s:?}: width and height must be at least 1"));
    }
    Ok((w, h))
}

fn parse_range(s: &str) -> Result<(u32, u32), String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("{s:?} is not A..B"))?;
    let n = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("{v:?} in {s:?} is not a frame number"))
    };
    let (a, b) = (n(a)?, n(b)?);
    if b <= a {
        return Err(format!("{s:?}: the range is empty (B must exceed A)"));
    }
    Ok((a, b))
}

fn parse_rgb(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("{s:?} is not R,G,B"));
    }
    let mut c = [0.0f32; 3];
    for (k, p) in parts.iter().enumerate() {
        let v: f32 = p
            .trim()
            .parse()
            .map_err(|_| format!("{p:?} in {s:?} is not a number"))?;
        if !(0.0..=1.0).contains(&v) {
            return Err(format!("{v} in {s:?} is outside [0, 1]"));
        }
        c[k] = v;
    }
    Ok(c)
}

fn renderer_desc(device: Option<&str>, validation: bool) -> RendererDesc {
    let mut desc = RendererDesc::from_env();
    desc.validation |= validation;
    if let Some(d) = device {
        desc.device = DeviceSelector::parse(d);
    }
    desc
}

/// The scene `args` name, with the command line's overrides applied.
fn build_scene(args: &RenderArgs) -> anyhow::Result<Scene> {
    let mut overrides = ashade::scene::Overrides {
        size: args.size,
        mode: args.mode,
        interpolation: args.interpolation,
        model: args.model,
        silhouettes: args.silhouettes,
        silhouette_width: args.silhouette_width,
        no_silhouettes: args.no_silhouettes,
        background: args.background,
        tessellation: args.tessellation,
        srgb: args.srgb,
        samples: args.samples,
    };
    let mut scene = match &args.scene {
        Some(path) => Scene::open(path, args.allow_outside_paths)?,
        // Built at the asked tessellation straight away, not at 64 stacks and again.
        None => Scene::lecture_sphere(overrides.tessellation.take().unwrap_or(64))?,
    };
    scene.apply(&overrides)?;
    Ok(scene)
}

fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    // Loading the scene and analysing its meshes is CPU work that needs no device: it runs on
    // a second thread while the Vulkan instance and device are created. A bad scene is
    // reported before a missing device.
    let desc = renderer_desc(args.device.as_deref(), args.validation);
    let (renderer, loaded) = std::thread::scope(|s| {
        let cpu = s.spawn(|| -> anyhow::Result<_> {
            let scene = build_scene(args)?;
            let mesh_build = started.elapsed();
            let analysis = ashade::SceneAnalysis::of(&scene, ashade::CullPolicy::Auto);
            Ok((scene, mesh_build, analysis))
        });
        let renderer = Renderer::new(&desc);
        let loaded = cpu
            .join()
            .unwrap_or_else(|_| Err(anyhow::anyhow!("loading the scene panicked")));
        (renderer, loaded)
    });
    let (scene, mesh_build, analysis) = loaded?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let mut renderer = renderer?;
    if args.explain {
        scene.validate()?;
        let (w, h) = scene.size;
        let what = args
            .scene
            .as_ref()
            .map_or("the canonical scene".into(), |p| p.display().to_string());
        println!(
            "plan for {what}: {w}x{h}, {} sample(s), {} object(s), {} light(s)",
            scene.samples,
            scene.objects.len(),
            scene.lights.len()
        );
        println!("{}", renderer.plan(&scene));
        return Ok(());
    }
    if args.turntable.is_some() || args.frames.is_some() {
        return sequence(&mut renderer, &scene, &analysis, args);
    }
    if args.shard.is_some() || args.serial {
        return Err(ashade::Error::limit("--shard / --serial", "given", "only with --turntable or --frames").into());
    }
    let output = args.output.clone().unwrap_or_else(|| PathBuf::from("ashade.png"));
    let options = ashade::PrepareOptions {
        normals: args.normals,
        ..Default::default()
    };
    let prepared = renderer.prepare_analysed(&scene, options, &analysis)?;
    let frame = renderer.draw(&prepared)?;
    drop(prepared);
    let png = frame.save_png_with(&output, args.png_compression)?;
    let log = renderer.validation_log();
    let device = renderer.device().info().name.clone();
    if args.timings {
        print_timings(
            renderer.stage_times(),
            (mesh_build, analysis.took()),
            &png,
            started.elapsed(),
        );
    }
    drop(renderer);
    println!(
        "wrote {} ({}x{}, {} triangles, {device}, {:.1} ms on the device)",
        output.display(),
        frame.width,
        frame.height,
        scene.triangle_count(),
        frame.gpu_wall.as_secs_f64() * 1e3
    );
    if log.errors() > 0 {
        anyhow::bail!("the validation layer reported {} errors", log.errors());
    }
    Ok(())
}

/// One line per stage of a single render, in the order they run, then the total.
/// `beside` is the mesh build and adjacency, which ran beside instance and device creation.
fn print_timings(
    stages: &[(&'static str, std::time::Duration)],
    beside: (std::time::Duration, std::time::Duration),
    png: &ashade::PngTimes,
    total: std::time::Duration,
) {
    let stage = |name: &str| stages.iter().find(|(s, _)| *s == name).map(|(_, d)| *d);
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    let rows = [
        ("instance", stage("instance")),
        ("device", stage("device")),
        ("pipelines", stage("pipelines")),
        ("mesh build", Some(beside.0)),
        ("adjacency", Some(beside.1 + stage("adjacency").unwrap_or_default())),
        ("upload", stage("upload")),
        ("first frame on the device", stage("frame on the device")),
        ("readback", stage("readback")),
        ("encode", Some(png.encode)),
        ("write", Some(png.write)),
    ];
    for (name, d) in rows {
        if let Some(d) = d {
            let note = if matches!(name, "mesh build" | "adjacency") {
                "  (on a second thread, beside instance and device)"
            } else {
                ""
            };
            println!("{name:>26}: {:8.1} ms{note}", ms(d));
        }
    }
    println!("{:>26}: {:8.1} ms ({} B of PNG)", "total", ms(total), png.bytes);
}

/// Renders a sequence — a turntable, an animation, or both: the scene is prepared once and
/// only its uniforms change per frame.
fn sequence(
    renderer: &mut Renderer,
    scene: &Scene,
    analysis: &ashade::SceneAnalysis,
    args: &RenderArgs,
) -> anyhow::Result<()> {
    let plan = ashade::sequence::SequencePlan::new(
        args.turntable,
        args.frames,
        args.output.as_ref().map(|p| p.display().to_string()),
        args.shard.as_deref(),
    )?;
    plan.create_folder()?;
    let frames = &plan.frames;
    let options = ashade::PrepareOptions {
        normals: args.normals,
        ..Default::default()
    };
    let mut prepared = renderer.prepare_analysed(scene, options, analysis)?;
    let progress = Progress::new(args.quiet);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let report = || {
        let d = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        let fps = d as f64 / progress.seconds();
        progress.update(d, frames.len(), &format!("frames, {fps:.1} frames/s"));
    };
    // Ctrl-C or SIGTERM: stop submitting, let the frames already rendered be written whole,
    // and exit non-zero; no temporary file is left behind.
    let interrupted = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        let _ = ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst));
    }
    let options = ashade::sequence::WriteOptions {
        serial: args.serial,
        compression: args.png_compression,
        stop: Some(&interrupted),
        ..Default::default()
    };
    let result = ashade::sequence::write_frames(renderer, &mut prepared, &plan, scene, options, &report);
    progress.finish();
    let r = result?;
    println!(
        "wrote {} frames ({}, shard {}/{}) in {:.1} s: {:.1} frames/s, {}; median render {:.1} ms, encode+write {:.1} ms",
        r.frames,
        plan.pattern,
        plan.shard.index,
        plan.shard.count,
        r.seconds,
        r.frames as f64 / r.seconds,
        if r.workers == 0 {
            "serial".to_string()
        } else {
            format!("{} frames in flight, {} encoding workers", ashade::FRAMES_IN_FLIGHT, r.workers)
        },
        r.render_ms,
        r.encode_ms,
    );
    Ok(())
}

fn devices(args: &DeviceArgs) -> anyhow::Result<()> {
    let instance = ashade::vk::Instance::new(&ashade::vk::InstanceDesc {
        validation: args.validation || RendererDesc::from_env().validation,
    })?;
    let list = ashade::vk::enumerate(&instance).context("listing devices")?;
    if list.is_empty() {
        println!("no Vulkan devices (install mesa-vulkan-drivers for lavapipe)");
    }
    for d in list {
        println!("{d}");
    }
    Ok(())
}

/// The one progress reporter of the binary: a bar on a terminal, else a plain line every 10 s
/// (and at the first and last step); nothing at all when quiet. Shared by threads.
struct Progress {
    bar: std::sync::OnceLock<indicatif::ProgressBar>,
    tty: bool,
    quiet: bool,
    started: std::time::Instant,
    last_line: std::sync::Mutex<Option<std::time::Instant>>,
}

impl Progress {
    fn new(quiet: bool) -> Progress {
        use std::io::IsTerminal as _;
        Progress {
            bar: std::sync::OnceLock::new(),
            tty: std::io::stderr().is_terminal(),
            quiet,
            started: std::time::Instant::now(),
            last_line: std::sync::Mutex::new(None),
        }
    }

    /// Seconds since the reporter was made.
    fn seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// `done` of `total` steps, the current one described by `what`.
    fn update(&self, done: usize, total: usize, what: &str) {
        if self.quiet {
            return;
        }
        if self.tty {
            let bar = self.bar.get_or_init(|| {
                let bar = indicatif::ProgressBar::new(total as u64);
                if let Ok(style) =
                    indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} eta {eta} {msg}")
                {
                    bar.set_style(style.progress_chars("=> "));
                }
                bar
            });
            bar.set_position(done as u64);
            bar.set_message(what.to_string());
        } else if let Ok(mut last) = self.last_line.lock() {
            if last.is_none_or(|t| t.elapsed().as_secs() >= 10) || done == total {
                eprintln!("[{:>5.0} s] {done}/{total} {what}", self.seconds());
                *last = Some(std::time::Instant::now());
            }
        }
    }

    /// Clears the bar, if one was drawn.
    fn finish(&self) {
        if let Some(bar) = self.bar.get() {
            bar.finish_and_clear();
        }
    }
}

fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    use ashade::bench::{self, BenchConfig};
    let mut cfg = if args.quick {
        BenchConfig::quick()
    } else {
        BenchConfig::full()
    };
    if let Some(n) = args.frames {
        cfg.frames = n.max(1);
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut renderer = Renderer::new(&renderer_desc(args.device.as_deref(), args.validation))?;
    let device = renderer.device().info().name.clone();
    let reporter = Progress::new(false);
    let started = std::time::Instant::now();
    let mut progress = |done: usize, total: usize, what: &str| reporter.update(done, total, what);
    if let Some(frames) = args.soak {
        let r = bench::soak(&mut renderer, frames, &mut |i, rss| {
            println!("frame {i:>6}: resident {rss:.1} MiB")
        })?;
        println!(
            "after frame 100: {:.1} MiB; peak over {frames} frames: {:.1} MiB",
            r.settled, r.peak
        );
        return Ok(());
    }
    if args.extremes {
        let rows = bench::extremes(&mut renderer)?;
        let md = bench::extremes_markdown(&rows, &device);
        std::fs::write(args.out.join("extremes.md"), &md)?;
        println!("{md}");
        return Ok(());
    }
    if let Some(objs) = &args.ab {
        let cull = bench::culling_ab(&mut renderer, objs, (1920, 1080), &cfg, &mut progress)?;
        let flat = bench::flat_ab(
            &mut renderer,
            &[64, 256],
            &[(512, 512), (1920, 1080)],
            &cfg,
            &mut progress,
        )?;
        let normals = bench::normals_ab(&mut renderer, &[16, 64, 256], (512, 512), &cfg, &mut progress)?;
        reporter.finish();
        bench::write_rows(&args.out.join("ab-culling.csv"), &cull)?;
        bench::write_rows(&args.out.join("ab-flat.csv"), &flat)?;
        bench::write_rows(&args.out.join("ab-normals.csv"), &normals)?;
        let md = bench::ab_markdown(&cull, &flat, &normals, &device, &cfg);
        std::fs::write(args.out.join("ab.md"), &md)?;
        println!("{md}");
        return Ok(());
    }
    if args.png {
        let scene = bench::scene_for(Preset::BlinnPhong, 256, 1, (1920, 1080))?;
        let frame = renderer.render(&scene)?;
        let rows = bench::png_settings(&frame, cfg.frames)?;
        let md = bench::png_markdown(&rows, "The canonical sphere, 256 stacks, Blinn-Phong, 1920x1080 RGB");
        std::fs::write(args.out.join("png.md"), &md)?;
        println!("{md}");
        return Ok(());
    }
    if !args.mesh_order.is_empty() {
        let rows = bench::mesh_order(&mut renderer, &args.mesh_order, (1920, 1080), &cfg, &mut progress)?;
        bench::write_rows(&args.out.join("mesh-order.csv"), &rows)?;
        let md = bench::mesh_order_markdown(&rows, &device, cfg.frames);
        std::fs::write(args.out.join("mesh-order.md"), &md)?;
        println!("{md}");
        return Ok(());
    }
    let rows = bench::run(&mut renderer, &cfg, &mut progress, &mut |line| {
        eprintln!("skipped: {line}")
    })?;
    reporter.finish();
    let orders = bench::convergence(&rows);
    bench::write_csv(&args.out.join("bench.csv"), &rows)?;
    bench::write_markdown(&args.out.join("bench.md"), &rows, &orders, &device)?;
    for &(w, h) in &cfg.sizes {
        let path = args.out.join(format!("bench-{w}x{h}.png"));
        if let Err(e) = bench::plot(&path, &rows, (w, h), &device) {
            eprintln!("warning: no plot for {w}x{h}: {e}");
        }
    }
    println!(
        "{} configurations in {:.0} s on {device}; wrote {}/bench.csv, bench.md and the plots",
        rows.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    for o in &orders {
        println!(
            "convergence order of {} at {}x{}: {:.2}",
            o.mode, o.width, o.height, o.order
        );
    }
    Ok(())
}

/// Exit code of `compare` when the images differ past the limits.
const DIFFERENT: u8 = 3;

fn load_png(path: &std::path::Path) -> Result<image::RgbImage, ashade::Error> {
    ashade::scene::Texture::load(path).map(|t| {
        let rgb = ashade::metrics::rgba_to_rgb(&t.rgba);
        image::RgbImage::from_raw(t.width, t.height, rgb).unwrap_or_default()
    })
}

fn compare(args: &CompareArgs) -> anyhow::Result<u8> {
    use ashade::metrics;
    let (a, e) = (load_png(&args.actual)?, load_png(&args.expected)?);
    if a.dimensions() != e.dimensions() {
        return Err(ashade::Error::Image {
            path: args.actual.clone(),
            message: format!(
                "is {:?}, but {} is {:?}",
                a.dimensions(),
                args.expected.display(),
                e.dimensions()
            ),
        }
        .into());
    }
    let stats = metrics::error_stats(
        a.width(),
        a.height(),
        &metrics::to_linear(&a),
        &metrics::to_linear(&e),
        None,
    );
    println!("{stats}");
    let mut different = false;
    if let Some(t) = args.threshold {
        let r = metrics::threshold_compare(&a, &e, t, args.deviation);
        println!(
            "{} pixels differ by more than {t}/255 within {} px",
            r.failed, args.deviation
        );
        if let Some(path) = &args.diff {
            ashade::Frame::from_rgb8(&r.difference).save_png(path)?;
        }
        different |= r.failed > 0;
    }
    if let Some(f) = args.flip {
        different |= stats.flip_mean > f;
    }
    Ok(if different { DIFFERENT } else { 0 })
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version: clap's own text, exit 0.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // Bad usage: one line, exit 2 (clap's hint about --help is left out).
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("bad usage").trim_start_matches("error: ");
            eprintln!("ashade: error: {first} (see ashade --help)");
            return ExitCode::from(2);
        }
    };
    let result = match &cli.command {
        Command::Render(a) => render(a).map(|()| 0),
        Command::Devices(a) => devices(a).map(|()| 0),
        Command::Compare(a) => compare(a),
        Command::Bench(a) => bench(a).map(|()| 0),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("ashade: error: {e:#}");
            let code = match e.downcast_ref::<ashade::Error>() {
                Some(ashade::Error::Interrupted(_)) => 130,
                Some(err) if err.is_input() => 2,
                _ => 1,
            };
            ExitCode::from(code)
        }
    }
}
