//! The binary end to end: what a user types, what files appear, what exit codes come back.

use std::path::{Path, PathBuf};
use std::process::Command;

fn ashade() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ashade"));
    c.env("ASHADE_VALIDATION", "1").current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn renders_the_canonical_scene_file_to_a_png() {
    let png = out_dir("cli-scene").join("x.png");
    let _ = std::fs::remove_file(&png);
    let out = ashade()
        .args(["render", "assets/scenes/lecture-sphere.toml", "--mode", "flat", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("vulkan"), "validation said something: {stderr}");
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (512, 512));
}

#[test]
fn renders_the_default_scene_and_an_obj_with_overrides() {
    let dir = out_dir("cli-default");
    let out = ashade()
        .args(["render", "--size", "64x48", "--tessellation", "8", "-o"])
        .arg(dir.join("d.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(image::open(dir.join("d.png")).unwrap().width(), 64);
    let out = ashade()
        .args(["render", "assets/models/teapot.obj", "--size", "80x60", "-o"])
        .arg(dir.join("t.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The framing camera puts the teapot in the middle: the centre pixel is not background.
    let img = image::open(dir.join("t.png")).unwrap().to_rgb8();
    assert_ne!(img.get_pixel(40, 30).0, [0, 0, 0]);
}

#[test]
fn bad_input_exits_2_with_one_line_and_no_file() {
    let dir = out_dir("cli-bad");
    let obj = dir.join("bad.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n").unwrap();
    let png = dir.join("never.png");
    for args in [
        vec!["render".into(), obj.display().to_string()],
        vec!["render".into(), "--size".into(), "0x10".into()],
        vec!["render".into(), "--tessellation".into(), "1".into()],
        vec!["render".into(), "--mode".into(), "nonsense".into()],
        vec!["render".into(), "does-not-exist.toml".into()],
    ] {
        let out = ashade().args(&args).arg("-o").arg(&png).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code();
        assert!(!png.exists(), "{args:?} left an output file");
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(!stderr.trim().is_empty(), "{args:?}: no message");
    }
    let out = ashade()
        .args(["render"])
        .arg(&obj)
        .arg("-o")
        .arg(&png)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("bad.obj:4:"), "names file and line: {stderr}");
}

#[test]
fn help_explains_every_option() {
    let out = ashade().args(["render", "--help"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for opt in [
        "--output",
        "--size",
        "--mode",
        "--tessellation",
        "--srgb",
        "--device",
        "--validation",
    ] {
        assert!(text.contains(opt), "render --help lacks {opt}");
    }
}

#[test]
fn compare_prints_figures_and_exits_3_past_the_threshold() {
    let dir = out_dir("cli-compare");
    let (a, b) = (dir.join("a.png"), dir.join("b.png"));
    for (p, mode) in [(&a, "flat"), (&b, "phong")] {
        let out = ashade()
            .args(["render", "--size", "64x64", "--mode", mode, "-o"])
            .arg(p)
            .output()
            .unwrap();
        assert!(out.status.success());
    }
    let same = ashade()
        .arg("compare")
        .arg(&a)
        .arg(&a)
        .args(["--threshold", "0"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&same.stdout);
    assert_eq!(same.status.code(), Some(0), "{text}");
    assert!(text.contains("RMSE 0.00000") && text.contains("FLIP mean"), "{text}");
    let differ = ashade()
        .arg("compare")
        .arg(&a)
        .arg(&b)
        .args(["--threshold", "4", "--diff"])
        .arg(dir.join("d.png"))
        .output()
        .unwrap();
    assert_eq!(
        differ.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&differ.stdout)
    );
    assert!(dir.join("d.png").exists());
    let flip_ok = ashade()
        .arg("compare")
        .arg(&a)
        .arg(&b)
        .args(["--flip", "1.0"])
        .output()
        .unwrap();
    assert_eq!(flip_ok.status.code(), Some(0));
    let missing = ashade()
        .arg("compare")
        .arg(&a)
        .arg(dir.join("nope.png"))
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
}
