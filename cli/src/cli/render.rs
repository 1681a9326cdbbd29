//! `ashade render` (one image or a sequence) and `ashade devices`.

use std::path::PathBuf;

use anyhow::Context as _;
use ashade::budget::Budget;
use ashade::vk::DeviceSelector;
use ashade::{Renderer, RendererDesc, Scene};

use super::args::{DeviceArgs, RenderArgs};
use super::progress::Progress;
use ashade::scene::Tessellation;
use ashade::Pass;

pub fn renderer_desc(device: Option<&str>, validation: bool) -> RendererDesc {
    let mut desc = RendererDesc::from_env();
    desc.validation |= validation;
    if let Some(d) = device {
        desc.device = DeviceSelector::parse(d);
    }
    desc
}

/// The scene `args` name, with the command line's overrides applied.
fn build_scene(args: &RenderArgs) -> anyhow::Result<Scene> {
    let mut overrides = args.overrides.clone();
    let mut scene = match &args.scene {
        Some(path) => Scene::open(path, args.allow_outside_paths)?,
        // Built at the asked tessellation straight away, not at 64 stacks and again.
        None => match overrides.tessellation.take() {
            Some(Tessellation::Stacks(n)) => Scene::lecture_sphere(n)?,
            t => {
                overrides.tessellation = t;
                Scene::lecture_sphere(64)?
            }
        },
    };
    if let Some(which) = &args.camera {
        scene.use_camera(which)?;
    }
    if let Some(which) = &args.animation {
        scene.use_animation(which)?;
    }
    if !(args.fps.is_finite() && args.fps > 0.0) {
        return Err(ashade::Error::limit("--fps", args.fps, "a finite number > 0").into());
    }
    scene.fps = args.fps;
    scene.apply(&overrides)?;
    if args.float {
        scene.output = ashade::scene::OutputFormat::Float;
    }
    Ok(scene)
}

pub fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    // Loading the scene and analysing its meshes is CPU work that needs no device: it runs on
    // a second thread while the Vulkan instance and device are created. A bad scene is
    // reported before a missing device.
    let desc = renderer_desc(args.device.as_deref(), args.validation);
    let (renderer, loaded) = std::thread::scope(|s| {
        let cpu = s.spawn(|| -> anyhow::Result<_> {
            let scene = build_scene(args)?;
            let budget = budget_asked(args, &scene)?;
            let mesh_build = started.elapsed();
            let analysis = ashade::SceneAnalysis::of(&scene);
            Ok((scene, mesh_build, analysis, budget))
        });
        let renderer = Renderer::new(&desc);
        let loaded = cpu
            .join()
            .unwrap_or_else(|_| Err(anyhow::anyhow!("loading the scene panicked")));
        (renderer, loaded)
    });
    let (scene, mesh_build, analysis, budget) = loaded?;
    let mut renderer = renderer?;
    if !args.quiet {
        renderer.set_progress(Some(std::sync::Arc::new(|what: &str| eprintln!("ashade: {what}"))));
    }
    let sequence_asked = args.turntable.is_some() || args.frames.is_some();
    if args.passes != [Pass::Color] && sequence_asked {
        return Err(ashade::Error::limit(
            "--passes",
            "given",
            "only for a single frame (not --turntable or --frames) for now",
        )
        .into());
    }
    if args.shard.is_some() && !sequence_asked {
        return Err(ashade::Error::limit("--shard", "given", "only with --turntable or --frames").into());
    }
    let options = ashade::PrepareOptions {
        normals: args.normals,
        draw: Pass::draw_options(&args.passes),
        budget,
        ..Default::default()
    };
    // The library applies the budget while planning: the choice, and so the image, is the
    // same through `ashade batch` and Python.
    let plan = renderer.plan_analysed(&scene, options, Some(&analysis))?;
    for w in &plan.scene().warnings {
        eprintln!("warning: {w}");
    }
    if args.explain {
        let s = plan.scene();
        let (w, h) = s.size;
        let what = args
            .scene
            .as_ref()
            .map_or("the canonical scene".into(), |p| p.display().to_string());
        say!(
            "plan for {what}: {w}x{h}, {}, {} object(s), {} light(s)",
            ashade::budget::Sampling {
                samples: s.samples,
                per_sample: s.shades_per_sample(),
            },
            s.objects.len(),
            s.lights.len()
        );
        if let Some(c) = &plan.budget {
            say_part!("{c}");
        }
        say!("{plan}");
        return Ok(());
    }
    if sequence_asked {
        let log = renderer.validation_log();
        let result = sequence(&mut renderer, &plan, args);
        // Every Vulkan object destroyed before the log is read: leak reports arrive last.
        drop(renderer);
        result?;
        return validation_clean(&log);
    }
    let output = args.output.clone().unwrap_or_else(|| PathBuf::from("ashade.png"));
    let prepared = renderer.prepare_plan(&plan)?;
    let frame = renderer.draw_with(&prepared, options.draw)?;
    drop(prepared);
    let log = renderer.validation_log();
    let device = renderer.device().info().name.clone();
    let stages = renderer.stage_times().to_vec();
    let scene = plan.scene();
    // The frame is the host's now: the renderer is torn down (every Vulkan object destroyed,
    // the layer's leak reports counted in `log`) on a second thread while this one encodes
    // and writes the files.
    let (png, wrote) = std::thread::scope(|s| {
        s.spawn(move || drop(renderer));
        write_passes(&frame, scene, &output, args)
    })?;
    if args.timings {
        print_timings(&stages, (mesh_build, analysis.took()), &png, started.elapsed());
    }
    say!(
        "wrote {} ({}x{}, {} triangles, {device}, {:.1} ms on the device)",
        wrote.display(),
        frame.width,
        frame.height,
        scene.triangle_count(),
        frame.gpu_wall.as_secs_f64() * 1e3
    );
    validation_clean(&log)
}

/// An error when the validation layer reported any (read once the renderer is gone).
pub(super) fn validation_clean(log: &ashade::vk::ValidationLog) -> anyhow::Result<()> {
    if log.errors() > 0 {
        anyhow::bail!("the validation layer reported {} errors", log.errors());
    }
    Ok(())
}

/// One line per stage of a single render, in the order they run, then the total.
/// `beside` is the mesh build and adjacency, which ran beside instance and device creation;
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
        ("mesh build", Some(beside.0)),
        ("adjacency", Some(beside.1)),
        ("error budget's thumbnails", stage("budget thumbnails")),
        ("plan", stage("plan")),
        ("pipelines", stage("pipelines")),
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
            say!("{name:>26}: {:8.1} ms{note}", ms(d));
        }
    }
    say!("{:>26}: {:8.1} ms ({} B of PNG)", "total", ms(total), png.bytes);
}

/// Renders a sequence — a turntable, an animation, or both: the scene is prepared once and
/// only its uniforms change per frame.
fn sequence(renderer: &mut Renderer, plan_of_scene: &ashade::Plan, args: &RenderArgs) -> anyhow::Result<()> {
    let scene = plan_of_scene.scene();
    let plan = ashade::sequence::SequencePlan::new(
        args.turntable,
        args.frames,
        args.output.as_ref().map(|p| p.display().to_string()),
        args.shard.as_deref(),
    )?;
    plan.create_folder()?;
    let frames = &plan.frames;
    let mut prepared = renderer.prepare_plan(plan_of_scene)?;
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
        compression: args.png_compression,
        stop: Some(&interrupted),
        ..Default::default()
    };
    let result = ashade::sequence::write_frames(renderer, &mut prepared, &plan, scene, options, &report);
    progress.finish();
    let r = result?;
    say!(
        "wrote {} frames ({}, shard {}/{}) in {:.1} s: {:.1} frames/s, {} frames in flight, {} encoding workers; median render {:.1} ms, encode+write {:.1} ms",
        r.frames,
        plan.pattern,
        plan.shard.index,
        plan.shard.count,
        r.seconds,
        r.frames as f64 / r.seconds,
        ashade::FRAMES_IN_FLIGHT,
        r.workers,
        r.render_ms,
        r.encode_ms,
    );
    Ok(())
}

pub fn devices(args: &DeviceArgs) -> anyhow::Result<()> {
    let instance = ashade::vk::Instance::new(&ashade::vk::InstanceDesc {
        validation: args.validation || RendererDesc::from_env().validation,
    })?;
    let list = ashade::vk::enumerate(&instance).context("listing devices")?;
    if list.is_empty() {
        say!("no Vulkan devices (install mesa-vulkan-drivers for lavapipe)");
    }
    for d in list {
        say!("{d}");
    }
    Ok(())
}

/// The error budget the command line asks for: `--max-error` (samples chosen too), or the
/// default with `--tessellation auto` (the scene's sample count kept); else the scene's own.
fn budget_asked(args: &RenderArgs, scene: &Scene) -> anyhow::Result<Budget> {
    if let (Some(_), Some(Tessellation::Stacks(n))) = (args.max_error.or(scene.max_error), args.overrides.tessellation)
    {
        return Err(ashade::Error::limit("--tessellation", n, "auto (or nothing) with --max-error").into());
    }
    // The budget chooses the shadow maps as it chooses the stacks.
    if args.max_error.or(scene.max_error).is_some() {
        let o = &args.overrides;
        for (flag, value) in [("--shadow-map", o.shadow_map), ("--shadow-kernel", o.shadow_kernel)] {
            if let Some(v) = value {
                return Err(ashade::Error::limit(flag, v, "nothing with --max-error: the budget chooses it").into());
            }
        }
    }
    Ok(match (args.max_error, args.overrides.tessellation) {
        (Some(e), _) if !(e.is_finite() && e > 0.0) => {
            return Err(ashade::Error::limit("--max-error", e, "a positive RMSE, e.g. 0.006").into())
        }
        (Some(max_error), _) => Budget::Within {
            max_error,
            choose_samples: true,
        },
        (None, Some(Tessellation::Auto)) if scene.max_error.is_none() => Budget::Within {
            max_error: ashade::budget::DEFAULT_MAX_ERROR,
            choose_samples: false,
        },
        _ => Budget::Scene,
    })
}

/// Writes the passes `args` asks for from `frame` beside `output`, saying each but the
/// colour PNG (the caller's summary names it); gives the PNG's timings and the main file.
fn write_passes(
    frame: &ashade::Frame,
    scene: &Scene,
    output: &std::path::Path,
    args: &RenderArgs,
) -> anyhow::Result<(ashade::PngTimes, PathBuf)> {
    let w = ashade::passes::write_passes(
        frame,
        &scene.camera,
        output,
        &args.passes,
        args.float,
        args.png_compression,
    )?;
    for path in w.files.iter().skip(args.passes.contains(&Pass::Color) as usize) {
        say!("wrote {}", path.display());
    }
    let main = w.files.first().cloned().unwrap_or_else(|| output.to_path_buf());
    Ok((w.png, main))
}
