//! Turntables: each frame of a sequence, drawn from one prepared scene with only its uniforms
//! re-written, equals a fresh render at the same camera; shards split a sequence exactly.

#[path = "../../tests/common/mod.rs"]
mod common;

use std::process::Command;

use ashade::shading::Preset;
use ashade::Scene;
use common::{assert_clean, renderer};

#[test]
fn turntable_frames_equal_single_renders_at_the_same_camera() {
    let mut scene = Scene::lecture_sphere(24).unwrap();
    scene.size = (64, 48);
    scene.set_preset(Preset::Gooch);
    scene.lights.push(ashade::scene::Light::Point {
        position: glam::DVec3::new(-2.0, 1.0, 2.0),
        color: [0.3; 3],
        falloff: ashade::scene::Falloff::None,
    });
    let mut r = renderer();
    let mut prepared = r.prepare(&scene).unwrap();
    let n = 12;
    let mut frames = Vec::new();
    for k in 0..n {
        let mut s = scene.clone();
        s.camera = scene.camera.orbit(k, n);
        r.update(&mut prepared, &s).unwrap();
        let seq = r.draw(&prepared).unwrap();
        let single = r.render(&s).unwrap();
        assert_eq!(seq.rgba, single.rgba, "frame {k} differs from a single render");
        frames.push(seq.rgba);
    }
    // The camera really moves (frames differ) and comes back round (frame 0 = frame n).
    assert_ne!(frames[0], frames[3]);
    let mut s = scene.clone();
    s.camera = scene.camera.orbit(n, n);
    r.update(&mut prepared, &s).unwrap();
    assert_eq!(r.draw(&prepared).unwrap().rgba, frames[0]);
    // A scene with other objects cannot be an update of this one.
    let mut other = scene.clone();
    other.objects.push(other.objects[0].clone());
    assert!(r.update(&mut prepared, &other).is_err());
    drop(prepared);
    assert_clean(r);
}

#[test]
fn the_pipelined_sequence_gives_the_same_frames_in_order() {
    let mut scene = Scene::lecture_sphere(16).unwrap();
    scene.size = (48, 40);
    scene.set_preset(Preset::BlinnPhong);
    let n = 7u32;
    let mut r = renderer();
    let mut prepared = r.prepare(&scene).unwrap();
    let mut got: Vec<(usize, Vec<u8>)> = Vec::new();
    let base = scene.clone();
    r.render_sequence(
        &mut prepared,
        n as usize,
        &mut |k| {
            let mut s = base.clone();
            s.camera = base.camera.orbit(k as u32, n);
            Ok(s)
        },
        &mut |k, frame| {
            got.push((k, frame.rgba));
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(
        got.iter().map(|g| g.0).collect::<Vec<_>>(),
        (0..n as usize).collect::<Vec<_>>(),
        "in order"
    );
    for (k, rgba) in &got {
        let mut s = scene.clone();
        s.camera = scene.camera.orbit(*k as u32, n);
        assert_eq!(&r.render(&s).unwrap().rgba, rgba, "frame {k}");
    }
    // An error from the consumer stops the sequence cleanly; the renderer is usable after.
    let err = r.render_sequence(&mut prepared, 5, &mut |_| Ok(base.clone()), &mut |k, _| {
        if k == 2 {
            Err(ashade::Error::Unsupported("stop".into()))
        } else {
            Ok(())
        }
    });
    assert!(err.is_err());
    // Each frame's scene is checked as `update` checks it: a resized or non-finite scene is
    // refused, naming the frame, before anything is drawn from it.
    for bad in [
        Scene {
            size: (40, 40),
            ..base.clone()
        },
        {
            let mut s = base.clone();
            s.camera.eye.x = f64::NAN;
            s
        },
    ] {
        let mut frames = 0;
        let err = r
            .render_sequence(
                &mut prepared,
                4,
                &mut |k| Ok(if k == 2 { bad.clone() } else { base.clone() }),
                &mut |_, _| {
                    frames += 1;
                    Ok(())
                },
            )
            .expect_err("a bad frame is refused");
        assert_eq!(frames, 2, "the frames before it are delivered: {err}");
        assert!(r.update(&mut prepared, &bad).is_err());
    }
    r.render(&scene).unwrap();
    drop(prepared);
    assert_clean(r);
}

#[test]
fn an_interrupted_turntable_leaves_only_whole_frames_and_no_temporary_file() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("turntable-killed");
    let _ = std::fs::remove_dir_all(&dir);
    let mut child = Command::new(env!("CARGO_BIN_EXE_ashade"))
        .args([
            "render",
            "--size",
            "640x480",
            "--tessellation",
            "128",
            "--turntable",
            "400",
            "-q",
            "-o",
        ])
        .arg(dir.join("f-{:04}.png"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Kill it mid-run, once some frames are out.
    let t = std::time::Instant::now();
    while std::fs::read_dir(&dir).map(|d| d.count()).unwrap_or(0) < 5 && t.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SIGTERM, as a scheduler sends: the run stops, writes what it rendered, exits 130.
    let term = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(term.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    assert!(
        stderr.contains("interrupted") && stderr.lines().count() == 1,
        "{stderr}"
    );
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.len() >= 5 && names.len() < 400, "{} files", names.len());
    for n in &names {
        assert!(!n.ends_with(".part"), "temporary file left: {n}");
        let img = image::open(dir.join(n)).unwrap_or_else(|e| panic!("{n} is not a whole PNG: {e}"));
        assert_eq!((img.width(), img.height()), (640, 480));
    }
}

#[test]
fn shards_of_a_turntable_write_their_frames_only() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("turntable");
    let _ = std::fs::remove_dir_all(&dir);
    for shard in ["0/3", "1/3", "2/3"] {
        let out = Command::new(env!("CARGO_BIN_EXE_ashade"))
            .env("ASHADE_VALIDATION", "1")
            .args([
                "render",
                "--size",
                "32x32",
                "--turntable",
                "8",
                "--shard",
                shard,
                "-q",
                "-o",
            ])
            .arg(dir.join("frame-{:03}.png"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(
            out.stderr.is_empty(),
            "--quiet printed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        if shard == "1/3" {
            let mut names: Vec<String> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            names.sort();
            assert_eq!(
                names,
                [
                    "frame-000.png",
                    "frame-001.png",
                    "frame-003.png",
                    "frame-004.png",
                    "frame-006.png",
                    "frame-007.png"
                ]
            );
        }
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        8,
        "three shards cover the eight frames"
    );
    let bad = Command::new(env!("CARGO_BIN_EXE_ashade"))
        .args(["render", "--turntable", "4", "--shard", "3/3"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn an_animated_scene_renders_its_frame_range_and_each_frame_is_right() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("animation");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene_path = dir.join("spin.toml");
    std::fs::write(
        &scene_path,
        "[output]\nsize = [48, 48]\n[camera]\neye = [0, 1, 4]\ntarget = [0, 0, 0]\n\
         [[object]]\nmesh = \"cube\"\nmode = \"gooch\"\nspin = [0, 15, 5]\nscale = [0.8, 0.8, 0.8]\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_ashade"))
        .env("ASHADE_VALIDATION", "1")
        .arg("render")
        .arg(&scene_path)
        .args(["--frames", "3..8", "--shard", "1/2", "-q", "-o"])
        .arg(dir.join("out/f-{:02}.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut names: Vec<String> = std::fs::read_dir(dir.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    // Frames 3..8 are 3, 4, 5, 6, 7; the second of two shards takes 4 and 6.
    assert_eq!(names, ["f-04.png", "f-06.png"]);
    let scene = Scene::load(&scene_path).unwrap();
    assert!(scene.is_animated());
    let mut r = renderer();
    for k in [4u32, 6] {
        let want = r.render(&scene.at_frame(k)).unwrap().to_rgb8();
        let got = image::open(dir.join(format!("out/f-{k:02}.png"))).unwrap().to_rgb8();
        assert_eq!(got, want, "frame {k}");
    }
    assert_ne!(
        r.render(&scene.at_frame(4)).unwrap().rgba,
        r.render(&scene.at_frame(6)).unwrap().rgba,
        "it moves"
    );
    assert_clean(r);
}

#[test]
fn a_120_frame_turntable_writes_120_correct_pngs() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("turntable-120");
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_ashade"))
        .env("ASHADE_VALIDATION", "1")
        .args([
            "render",
            "--size",
            "24x24",
            "--tessellation",
            "12",
            "--mode",
            "phong",
            "--turntable",
            "120",
            "-q",
            "-o",
        ])
        .arg(dir.join("frame-{:04}.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 120);
    let mut scene = Scene::lecture_sphere(12).unwrap();
    scene.size = (24, 24);
    scene.set_preset(Preset::Phong);
    let mut r = renderer();
    for k in 0..120u32 {
        let mut s = scene.clone();
        s.camera = scene.camera.orbit(k, 120);
        let want = r.render(&s).unwrap().to_rgb8();
        let got = image::open(dir.join(format!("frame-{k:04}.png"))).unwrap().to_rgb8();
        assert_eq!(got, want, "frame {k}");
    }
    assert_clean(r);
}
