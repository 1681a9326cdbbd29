//! The binary end to end: what a user types, what files appear, what exit codes come back.

#[path = "../../tests/common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn ashade() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ashade"));
    c.env("ASHADE_VALIDATION", "1")
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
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

/// The bad-input cases of the extremes list (1–15 and 25), through the binary: exit code 2,
/// one line on stderr naming the file, line or value, and no output file.
#[test]
fn every_bad_input_case_exits_2_with_one_line_and_no_file() {
    let dir = out_dir("cli-extremes");
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n";
    let obj = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let scene = |name: &str, body: &str| {
        let p = dir.join(name);
        std::fs::write(&p, format!("[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n{body}")).unwrap();
        p.display().to_string()
    };
    let png = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).unwrap();
    // A PNG whose header claims 20000x20000 (case 12), and one wider than any device (13).
    png("huge.png", &common::png_header(20000, 20000));
    let wide = image::RgbImage::new(16385, 1);
    wide.save(dir.join("wide.png")).unwrap();
    let checker = std::fs::read(concat!(
        concat!(env!("CARGO_MANIFEST_DIR"), "/.."),
        "/assets/textures/checker.png"
    ))
    .unwrap();
    png("truncated.png", &checker[..checker.len() / 2]);
    std::fs::write(dir.join("m-5.mtl"), "newmtl m\nNs -5\n").unwrap();
    let textured =
        |t: &str| format!("[[object]]\nmesh = \"sphere\"\nmode = \"textured\"\n[object.material]\ntexture = \"{t}\"\n");
    let cases: Vec<(&str, Vec<String>, &str)> = vec![
        ("1", vec![obj("c1.obj", &format!("{tri}f 0 1 2\n"))], "c1.obj:6"),
        ("2", vec![obj("c2.obj", &format!("{tri}f 1 2 4\n"))], "c2.obj:6"),
        (
            "3",
            vec![obj("c3.obj", &format!("{tri}f 1/-100 2/1 3/1\n"))],
            "c3.obj:6",
        ),
        (
            "4",
            vec![obj("c4.obj", &format!("{tri}f 1//-6148914691236517207 2//1 3//1\n"))],
            "c4.obj:6",
        ),
        (
            "5",
            vec![obj("c5.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")],
            "c5.obj:1",
        ),
        ("7", vec![obj("c7.obj", "")], "nothing to render"),
        ("9", vec![scene("c9.toml", &textured("missing.png"))], "missing.png"),
        (
            "10",
            vec![obj("c10.obj", &format!("mtllib /etc/passwd\n{tri}f 1 2 3\n"))],
            "outside",
        ),
        (
            "11",
            vec![obj("c11.obj", &format!("mtllib m-5.mtl\nusemtl m\n{tri}f 1 2 3\n"))],
            "shininess",
        ),
        ("12", vec![scene("c12.toml", &textured("huge.png"))], "limit"),
        ("13", vec![scene("c13.toml", &textured("wide.png"))], "wide.png"),
        (
            "14",
            vec![scene("c14.toml", &textured("truncated.png"))],
            "truncated.png",
        ),
        ("15a", vec!["--size".into(), "0x0".into()], "0x0"),
        ("15b", vec!["--size".into(), "20000x20000".into()], "20000x20000"),
        (
            "25a",
            vec![scene(
                "c25a.toml",
                "[[light]]\ntype = \"directional\"\ndirection = [0, 0, 0]\n[[object]]\nmesh = \"sphere\"\n",
            )],
            "direction",
        ),
        (
            "25b",
            vec![scene("c25b.toml", "fov_y = 180\n[[object]]\nmesh = \"sphere\"\n")],
            "fov",
        ),
    ];
    for (case, args, needle) in cases {
        let out = dir.join(format!("out-{case}.png"));
        let run = ashade().arg("render").args(&args).arg("-o").arg(&out).output().unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "case {case}: {stderr}");
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.starts_with("warning:")).collect();
        assert_eq!(lines.len(), 1, "case {case}: {stderr}");
        assert!(lines[0].contains(needle), "case {case}: {stderr}");
        assert!(!out.exists(), "case {case} left an output file");
    }
    // A device failure is exit code 1.
    let run = ashade()
        .args(["render", "--device", "no such gpu", "-o"])
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stderr));
}

#[test]
fn a_failed_render_leaves_the_previous_file_untouched() {
    let dir = out_dir("cli-atomic");
    let png = dir.join("keep.png");
    let ok = ashade()
        .args(["render", "--size", "32x32", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(ok.status.success());
    let before = std::fs::read(&png).unwrap();
    let bad = ashade()
        .args(["render", "--size", "32x32", "--tessellation", "1", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert_eq!(std::fs::read(&png).unwrap(), before);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".part"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
#[cfg(feature = "fault-injection")]
fn a_validation_error_at_teardown_fails_a_render_and_a_sequence() {
    // ASHADE_FAULT injects one ERROR as the instance is destroyed, after every device: a path
    // that read the log before tearing down (as the sequence path once did) would miss it.
    let dir = out_dir("cli-fault");
    let single = dir.join("one.png");
    let pattern = dir.join("seq-{}.png");
    let (single, pattern) = (single.to_str().unwrap(), pattern.to_str().unwrap());
    let base = ["render", "--size", "48x48"];
    for extra in [vec!["-o", single], vec!["--turntable", "2", "-o", pattern]] {
        let args: Vec<&str> = base.iter().copied().chain(extra).collect();
        let clean = ashade().args(&args).output().unwrap();
        assert!(
            clean.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&clean.stderr)
        );
        let faulty = ashade()
            .env("ASHADE_FAULT", "validation-error-at-exit")
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&faulty.stderr);
        assert_eq!(faulty.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("the validation layer reported 1 errors"),
            "{args:?}: {stderr}"
        );
        assert!(
            stderr.contains("injected at instance destruction"),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
#[cfg(feature = "fault-injection")]
fn every_fallible_vulkan_call_failed_in_turn_exits_1_with_one_line_and_no_partial_file() {
    // ASHADE_FAULT=vk-call:K fails the K-th hooked call of the process (renderer creation
    // included) and ASHADE_FAULT_REPORT names the file where the process says which it was.
    let dir = out_dir("cli-vk-faults");
    let report = dir.join("report.txt");
    let run = |k: u64, args: &[&str]| {
        let _ = std::fs::remove_file(&report);
        let out = ashade()
            .env("ASHADE_FAULT", format!("vk-call:{k}"))
            .env("ASHADE_FAULT_REPORT", &report)
            .args(args)
            .output()
            .unwrap();
        let text = std::fs::read_to_string(&report).unwrap_or_else(|_| panic!("{args:?} k={k}: no fault report"));
        let field = |name: &str| {
            text.split_whitespace()
                .find_map(|f| f.strip_prefix(name))
                .unwrap_or_else(|| panic!("{text}"))
                .to_string()
        };
        (out, field("calls=").parse::<u64>().unwrap(), field("failed="))
    };
    let single = dir.join("one.png");
    let pattern = dir.join("seq-{}.png");
    let common = [
        "render",
        "--size",
        "40x40",
        "--mode",
        "phong",
        "--silhouettes",
        "--validation",
        "-q",
    ];
    let mut swept = 0;
    for extra in [
        vec!["--samples", "4", "-o", single.to_str().unwrap()],
        vec!["--turntable", "3", "-o", pattern.to_str().unwrap()],
    ] {
        let args: Vec<&str> = common.iter().copied().chain(extra.iter().copied()).collect();
        let (clean, total, none) = run(0, &args);
        assert!(clean.status.success() && none == "-", "{args:?}: {clean:?}");
        assert!(total > 20, "{args:?}: only {total} hooked calls");
        for k in 1..=total {
            for f in std::fs::read_dir(&dir).unwrap().flatten() {
                if f.path().extension().is_some_and(|e| e == "png") {
                    std::fs::remove_file(f.path()).unwrap();
                }
            }
            let (out, _, failed) = run(k, &args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(!stderr.contains("panicked"), "{args:?} k={k}: {stderr}");
            let pngs: Vec<PathBuf> = std::fs::read_dir(&dir)
                .unwrap()
                .flatten()
                .map(|f| f.path())
                .filter(|p| p.file_name().is_some_and(|n| n != "report.txt"))
                .collect();
            // Whatever was written is a whole image, under its final name; nothing else.
            for p in &pngs {
                assert!(p.extension().is_some_and(|e| e == "png"), "{args:?} k={k}: left {p:?}");
                image::open(p).unwrap_or_else(|e| panic!("{args:?} k={k}: {p:?} is not a whole PNG: {e}"));
            }
            if out.status.success() {
                // gpu-allocator's one fallback (see tests/faults.rs): a recovered allocation.
                assert!(
                    ["vkAllocateMemory", "vkMapMemory"].contains(&failed.as_str()),
                    "k={k}: {failed}"
                );
                continue;
            }
            assert_eq!(out.status.code(), Some(1), "{args:?} k={k} ({failed}): {stderr}");
            let lines: Vec<&str> = stderr.lines().collect();
            assert_eq!(
                lines.len(),
                1,
                "{args:?} k={k} ({failed}): one line, no validation message: {stderr}"
            );
            assert!(
                lines[0].starts_with(&format!("ashade: error: Vulkan call {failed} failed")),
                "{args:?} k={k}: {stderr}"
            );
            if extra.contains(&"-o") && !extra.contains(&"--turntable") {
                assert!(pngs.is_empty(), "{args:?} k={k}: an image was written");
            }
            swept += 1;
        }
    }
    println!("{swept} failed calls, each exit 1 with one line");
}

/// Counts the elements of a JUnit report by name, parsing it as XML (quick-xml): testcase,
/// failure and skipped.
fn junit_counts(path: &Path) -> (usize, usize, usize) {
    use quick_xml::events::Event;
    let text = std::fs::read_to_string(path).unwrap();
    let mut reader = quick_xml::Reader::from_str(&text);
    let (mut cases, mut failures, mut skipped) = (0, 0, 0);
    loop {
        match reader
            .read_event()
            .unwrap_or_else(|e| panic!("{}: not XML: {e}", path.display()))
        {
            Event::Start(e) | Event::Empty(e) => match e.name().as_ref() {
                b"testcase" => cases += 1,
                b"failure" => failures += 1,
                b"skipped" => skipped += 1,
                _ => {}
            },
            Event::Eof => break,
            _ => {}
        }
    }
    (cases, failures, skipped)
}

#[test]
fn conform_lists_the_library_cases_runs_them_all_and_writes_junit() {
    let want: Vec<String> = ashade::conform::cases().into_iter().map(|c| c.name).collect();
    let list = ashade().args(["conform", "--list"]).output().unwrap();
    assert!(list.status.success());
    let listed: Vec<String> = String::from_utf8_lossy(&list.stdout)
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(listed, want, "ashade conform --list and the library's list differ");
    let some = ashade()
        .args(["conform", "--list", "--filter", "matrix.phong.*.point.1x"])
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&some.stdout).lines().count(),
        4,
        "one per shape"
    );

    let dir = out_dir("conform-all");
    let junit = dir.join("report.xml");
    let run = ashade()
        .args(["conform", "--junit"])
        .arg(&junit)
        .arg("--out")
        .arg(dir.join("failures"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}{}", String::from_utf8_lossy(&run.stderr));
    let lines: Vec<&str> = stdout.lines().filter(|l| l.contains(" ... ")).collect();
    assert_eq!(lines.len(), want.len());
    for (line, name) in lines.iter().zip(&want) {
        assert!(line.starts_with(&format!("{name} ... ")), "{line}");
        assert!(
            line.contains(" ... Pass (") || line.contains(" ... NotSupported ("),
            "{line}"
        );
    }
    let not_supported = lines.iter().filter(|l| l.contains("NotSupported")).count();
    assert!(stdout.contains(&format!(
        "{} cases: {} Pass, 0 Fail, {not_supported} NotSupported",
        want.len(),
        want.len() - not_supported
    )));
    assert!(
        stdout.starts_with("device: "),
        "the report opens with the device and its limits"
    );
    // Every reference case passes with its bias inside the bound, and the report says how
    // far inside the nearest one is.
    let margin: f64 = stdout
        .split("tile bias: the nearest to its bound lies ")
        .nth(1)
        .and_then(|t| t.split('/').next())
        .and_then(|m| m.parse().ok())
        .unwrap_or_else(|| panic!("no bias margin in the report:\n{stdout}"));
    assert!(margin >= 0.0, "{margin}");
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(
        xml.contains("tile bias +") || xml.contains("tile bias -"),
        "the JUnit report carries the bias"
    );
    assert_eq!(junit_counts(&junit), (want.len(), 0, not_supported));
}

#[test]
#[cfg(feature = "fault-injection")]
fn conform_on_a_broken_renderer_exits_3_and_writes_each_failures_images() {
    // ASHADE_FAULT=shading-ambient-x2 doubles the ambient term the GPU path uploads: a shading
    // defect the reference does not share.
    let dir = out_dir("conform-broken");
    let _ = std::fs::remove_dir_all(&dir);
    let junit = dir.join("report.xml");
    let run = ashade()
        .env("ASHADE_FAULT", "shading-ambient-x2")
        .args(["conform", "--filter", "matrix.*.sphere.distant.1x", "--junit"])
        .arg(&junit)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert_eq!(run.status.code(), Some(3), "{stdout}");
    let failed: Vec<&str> = stdout
        .lines()
        .filter_map(|l| l.split_once(" ... Fail (").map(|(name, _)| name))
        .collect();
    // Flat, Gouraud, Phong and Blinn-Phong use c_a; Gooch and the lecture's shader do not.
    assert_eq!(failed.len(), 4, "{stdout}");
    for name in &failed {
        for suffix in ["expected", "actual", "difference"] {
            let p = dir.join(format!("{name}-{suffix}.png"));
            image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
    }
    let (cases, failures, _) = junit_counts(&junit);
    assert_eq!((cases, failures), (6, failed.len()));
}

/// The shadow cases fail a map drawn without its depth bias (acne over every lit surface) and
/// a map looked up one texel off along its x, either way: every case but the grazing light's,
/// whose shadow's edges run along that axis.
#[test]
#[cfg(feature = "fault-injection")]
fn conform_fails_shadow_maps_without_their_bias_or_one_texel_off() {
    let cases: Vec<String> = (ashade::conform::cases().into_iter())
        .map(|c| c.name)
        .filter(|n| n.starts_with("shadows."))
        .collect();
    assert!(cases.len() >= 8, "{cases:?}");
    for (fault, spared) in [
        ("shadow-bias-x0", None),
        ("shadow-shift-x1", Some("shadows.grazing.")),
        ("shadow-shift-x-1", Some("shadows.grazing.")),
    ] {
        let run = ashade()
            .env("ASHADE_FAULT", format!("shading-{fault}"))
            .args(["conform", "--filter", "shadows.*", "--out"])
            .arg(out_dir("conform-shadows"))
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&run.stdout);
        assert_eq!(run.status.code(), Some(3), "{fault}:\n{stdout}");
        let failed: Vec<&str> = (stdout.lines())
            .filter_map(|l| l.split_once(" ... Fail (").map(|(name, _)| name))
            .collect();
        let want: Vec<&str> = (cases.iter())
            .map(String::as_str)
            .filter(|n| spared.is_none_or(|s| !n.starts_with(s)))
            .collect();
        assert_eq!(failed, want, "{fault}:\n{stdout}");
    }
}

/// Shading defects of one or a few percent in each term, every one below the per-pixel
/// tolerance (max at most 3/255, no pixel beyond 4/255), are caught by the bias bound in the
/// modes whose shading uses the term, and only there.
#[test]
#[cfg(feature = "fault-injection")]
fn conform_catches_defects_of_a_few_percent_below_the_per_pixel_tolerance() {
    let (lambert, highlights, textured, gooch) = (
        ["flat", "gouraud"].as_slice(),
        ["phong", "blinn-phong"].as_slice(),
        ["textured"].as_slice(),
        ["gooch"].as_slice(),
    );
    let cases: [(&str, Vec<&str>); 6] = [
        ("ambient-x1.1", [lambert, highlights].concat()),
        ("albedo-x1.015", [lambert, highlights, gooch].concat()),
        ("specular-x0.985", [highlights, gooch].concat()),
        ("exponent-x1.03", [highlights, gooch].concat()),
        ("gooch-x1.02", gooch.to_vec()),
        ("light-x1.01", [lambert, highlights, textured, gooch].concat()),
    ];
    for (fault, modes) in cases {
        let run = ashade()
            .env("ASHADE_FAULT", format!("shading-{fault}"))
            .args(["conform", "--filter", "matrix.*.sphere.distant.1x", "--out"])
            .arg(out_dir("conform-bias"))
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&run.stdout);
        let failed: Vec<&str> = stdout.lines().filter(|l| l.contains(" ... Fail (")).collect();
        let names: Vec<String> = modes.iter().map(|m| format!("matrix.{m}.sphere.distant.1x")).collect();
        let got: Vec<&str> = failed.iter().filter_map(|l| l.split(" ... ").next()).collect();
        assert_eq!(got, names, "{fault}:\n{stdout}");
        for line in failed {
            assert!(
                line.contains(" 0 px beyond") && line.contains("outside"),
                "{fault}: {line}"
            );
            let max: u32 = line
                .split("max ")
                .nth(1)
                .and_then(|m| m.split('/').next())
                .unwrap()
                .parse()
                .unwrap();
            assert!(max <= 3, "{fault}: {line}");
        }
    }
}

#[test]
fn conform_refuses_a_filter_that_selects_nothing_or_is_no_glob() {
    for filter in ["no-such-case", "[oops"] {
        let run = ashade().args(["conform", "--filter", filter]).output().unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{filter}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.contains("--filter"), "{stderr}");
    }
}

#[test]
fn sample_shading_is_asked_for_by_a_scene_file_or_the_command_line_and_explain_says_so() {
    let dir = out_dir("cli-sample-shading");
    let toml = dir.join("s.toml");
    std::fs::write(
        &toml,
        "[output]\nsize = [64, 48]\nsamples = 4\nsample_shading = true\n[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n[[object]]\nmesh = \"sphere\"\nmode = \"phong\"\n",
    )
    .unwrap();
    let explain = |args: &[&str]| {
        let out = ashade()
            .arg("render")
            .args(args)
            .arg("--explain")
            .arg("-o")
            .arg(dir.join("s.png"))
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        text
    };
    let from_file = explain(&[toml.to_str().unwrap()]);
    assert!(from_file.contains("4 sample(s), each shaded"), "{from_file}");
    let from_flag = explain(&["--size", "64x48", "--samples", "4", "--sample-shading"]);
    assert!(from_flag.contains("4 sample(s), each shaded"), "{from_flag}");
    let plain = explain(&["--size", "64x48", "--samples", "4"]);
    assert!(plain.contains("4 sample(s), 1 object"), "{plain}");
    // At one sample there is nothing to shade apart: said, not silently dropped.
    let out = ashade()
        .args(["render", "--size", "32x32", "--sample-shading", "-o"])
        .arg(dir.join("one.png"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && stderr.contains("does nothing at 1 sample"),
        "{stderr}"
    );
}
