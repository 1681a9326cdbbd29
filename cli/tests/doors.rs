//! One scene, one image, whichever door renders it: a scene file's `max_error` gives the same
//! choice and the same bytes through `ashade render`, `ashade batch` and the library (the
//! Python binding's `render` is this library call; python/tests checks it from Python), for
//! the canonical sphere and for a budgeted OBJ, whose levels of detail are measured first; and
//! a scene file's shadows, with a manifest's `shadows` equal to `--shadows`.

use std::path::{Path, PathBuf};
use std::process::Command;

use ashade::Scene;

fn ashade() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ashade"))
}

/// A fresh folder holding `scene.toml` with `text`.
fn folder(name: &str, text: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let teapot = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/models/teapot.obj");
    std::fs::copy(teapot, dir.join("teapot.obj")).unwrap();
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    dir
}

/// The PNG `ashade render` and `ashade batch` write of `dir/scene.toml` in `mode`, and the
/// triangle count each reports.
fn through_both_commands(dir: &Path, mode: &str) -> ((Vec<u8>, usize), (Vec<u8>, usize)) {
    let out = ashade()
        .args(["render", "--quiet", "--mode", mode, "-o"])
        .arg(dir.join("render.png"))
        .arg(dir.join("scene.toml"))
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{said}{}", String::from_utf8_lossy(&out.stderr));
    // "wrote PATH (WxH, N triangles, ...)"
    let triangles: usize = said
        .split(", ")
        .find_map(|part| part.strip_suffix(" triangles")?.parse().ok())
        .unwrap_or_else(|| panic!("no triangle count in {said:?}"));
    let manifest =
        format!(r#"{{"asset": "scene.toml", "name": "scene", "modes": ["{mode}"], "output": "{{name}}.png"}}"#);
    std::fs::write(dir.join("m.jsonl"), manifest).unwrap();
    let out = ashade()
        .args(["batch", "--quiet"])
        .arg(dir.join("m.jsonl"))
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let records = ashade::batch::read_records(&dir.join("out/records.jsonl")).unwrap();
    let record = records.values().next().expect("one record");
    assert_eq!(record.status, "ok", "{record:?}");
    (
        (std::fs::read(dir.join("render.png")).unwrap(), triangles),
        (
            std::fs::read(dir.join("out/scene.png")).unwrap(),
            record.triangles.expect("an ok record counts its triangles"),
        ),
    )
}

/// The library's render of the same file and mode: the path Python's `Renderer.render` takes.
fn through_the_library(dir: &Path, mode: &str) -> Vec<u8> {
    let mut scene = Scene::open(&dir.join("scene.toml"), false).unwrap();
    scene.set_preset(ashade::shading::parse_name("mode", mode).unwrap());
    let mut r = ashade::Renderer::new(&ashade::RendererDesc::from_env()).unwrap();
    r.render(&scene).unwrap().to_rgb8().into_raw()
}

fn check(name: &str, text: &str, mode: &str) -> usize {
    let dir = folder(name, text);
    let ((render, n_render), (batch, n_batch)) = through_both_commands(&dir, mode);
    assert_eq!(n_render, n_batch, "{name}: triangles drawn");
    assert!(
        render == batch,
        "{name}: ashade render and ashade batch wrote different PNGs"
    );
    let pixels = image::load_from_memory(&render).unwrap().to_rgb8().into_raw();
    assert!(
        pixels == through_the_library(&dir, mode),
        "{name}: the library drew other pixels"
    );
    n_render
}

#[test]
fn the_canonical_scene_with_a_budget_is_the_same_through_every_door() {
    let text = std::fs::read_to_string(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/scenes/lecture-sphere.toml"),
    )
    .unwrap()
    .replace("[output]\n", "[output]\nmax_error = 0.02\n");
    let triangles = check("doors-canonical", &text, "phong");
    // The budget chose: 64 stacks (16,128 triangles) is what the file asks without one.
    assert!(triangles < 16_128, "{triangles} triangles: the budget was not followed");
}

#[test]
fn a_budgeted_obj_is_the_same_through_every_door() {
    let text = "[output]\nsize = [96, 96]\nmax_error = 0.03\n[camera]\neye = [0, 1, 6]\ntarget = [0, 0.5, 0]\n\
                [[light]]\ntype = \"directional\"\ndirection = [1, 1, 1]\n[[object]]\nmesh = \"teapot.obj\"\n";
    let triangles = check("doors-obj", text, "gouraud");
    let full = Scene::open(&folder("doors-obj-full", text).join("scene.toml"), false).unwrap();
    assert!(
        triangles < full.triangle_count(),
        "{triangles} of {} triangles: no level of detail chosen",
        full.triangle_count()
    );
}

#[test]
fn a_shadowed_scene_is_the_same_through_every_door() {
    let text = std::fs::read_to_string(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/scenes/shadows.toml"),
    )
    .unwrap()
    .replace("shadows = true\n", "shadows = true\n[output]\nsize = [96, 96]\n");
    check("doors-shadows", &text, "gouraud");
    // A manifest's `shadows` over a file without them is the command line's `--shadows`.
    let dir = folder("doors-shadows-manifest", &text.replace("shadows = true\n", ""));
    let manifest =
        r#"{"asset": "scene.toml", "name": "scene", "shadows": true, "shadow_map": 512, "output": "{name}.png"}"#;
    std::fs::write(dir.join("m.jsonl"), manifest).unwrap();
    let batch = ashade()
        .args(["batch", "--quiet"])
        .arg(dir.join("m.jsonl"))
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(batch.status.success(), "{}", String::from_utf8_lossy(&batch.stderr));
    let render = ashade()
        .args(["render", "--quiet", "--shadows", "--shadow-map", "512", "-o"])
        .arg(dir.join("render.png"))
        .arg(dir.join("scene.toml"))
        .output()
        .unwrap();
    assert!(render.status.success(), "{}", String::from_utf8_lossy(&render.stderr));
    let plain = ashade()
        .args(["render", "--quiet", "-o"])
        .arg(dir.join("plain.png"))
        .arg(dir.join("scene.toml"))
        .output()
        .unwrap();
    assert!(plain.status.success());
    let read = |name: &str| std::fs::read(dir.join(name)).unwrap();
    assert!(
        read("out/scene.png") == read("render.png"),
        "batch's shadows differ from --shadows"
    );
    assert!(read("plain.png") != read("render.png"), "--shadows drew no shadow");
}
