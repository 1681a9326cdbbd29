//! `ashade batch`: every item recorded once, bad assets failing alone, resuming after a kill,
//! shards merging into the unsharded run, the shard from a job array's environment, and the
//! rules of docs/batch.md each on its own (the renderer's memory: batch_memory.rs).

#[path = "../../tests/common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use ashade::batch::{self, Record};

fn ashade() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ashade"))
}

/// `ashade batch DIR/m.jsonl --out DIR/out`.
fn batch_in(dir: &Path) -> Command {
    let mut c = ashade();
    c.arg("batch")
        .arg(dir.join("m.jsonl"))
        .arg("--out")
        .arg(dir.join("out"));
    c
}

/// A fresh folder with the teapot, a broken OBJ and a manifest of `lines`.
fn folder(name: &str, lines: &[&str]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let teapot = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/models/teapot.obj");
    std::fs::copy(teapot, dir.join("teapot.obj")).unwrap();
    std::fs::write(dir.join("bad.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    std::fs::write(dir.join("m.jsonl"), lines.join("\n")).unwrap();
    dir
}

fn records(path: &Path) -> Vec<Record> {
    let mut r: Vec<Record> = batch::read_records(path).unwrap().into_values().collect();
    r.sort_by_key(|r| r.item);
    r
}

/// Records without their timings, and errors without the folder, for comparing runs.
fn untimed(mut r: Vec<Record>, dir: &Path) -> Vec<Record> {
    let folder = dir.display().to_string();
    for r in &mut r {
        r.seconds = None;
        r.error = r.error.as_ref().map(|e| e.replace(&folder, ""));
    }
    r
}

const MIXED: &[&str] = &[
    r#"{"defaults": {"size": [48, 32], "modes": ["flat", "gooch"]}}"#,
    r#"{"asset": "teapot.obj", "views": 3}"#,
    r#"{"asset": "bad.obj"}"#,
    r#"{"asset": "missing.obj"}"#,
    r#"{"asset": "teapot.obj", "name": "passes", "modes": ["phong"], "passes": ["color", "depth", "id"]}"#,
];

#[test]
fn a_mixed_batch_writes_every_good_output_and_records_every_item() {
    let dir = folder("batch-mixed", MIXED);
    let out = batch_in(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(4), "{}", String::from_utf8_lossy(&out.stderr));
    let r = records(&dir.join("out/records.jsonl"));
    let status: Vec<(&str, &str)> = r.iter().map(|r| (r.name.as_str(), r.status.as_str())).collect();
    assert_eq!(
        status,
        [
            ("teapot", "ok"),
            ("bad", "failed"),
            ("missing", "failed"),
            ("passes", "ok")
        ]
    );
    assert!(r[1].error.as_ref().unwrap().contains("bad.obj:2"), "{:?}", r[1].error);
    assert!(r[2].error.as_ref().unwrap().contains("missing.obj"));
    assert_eq!(r[0].outputs.len(), 6, "2 modes x 3 views");
    assert_eq!(
        r[3].outputs,
        [
            "passes/phong-0.png",
            "passes/phong-0-depth.exr",
            "passes/phong-0-id.png"
        ]
    );
    for o in r.iter().flat_map(|r| &r.outputs) {
        assert!(dir.join("out").join(o).is_file(), "{o}");
    }
    assert_eq!(r[0].triangles, Some(6320));
    // A bad manifest line is named.
    std::fs::write(dir.join("worse.jsonl"), "{\"asset\": \"teapot.obj\"}\n{\"asset\": 3}\n").unwrap();
    let out = ashade().arg("batch").arg(dir.join("worse.jsonl")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("line 2"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_batch_killed_midway_resumes_without_redoing_a_finished_item() {
    let lines: Vec<String> = (0..12)
        .map(|k| format!(r#"{{"asset": "teapot.obj", "name": "t{k}", "size": [160, 120], "views": 8}}"#))
        .collect();
    let dir = folder("batch-resume", &lines.iter().map(String::as_str).collect::<Vec<_>>());
    let rec = dir.join("out/records.jsonl");
    let spawn = || {
        let mut c = batch_in(&dir);
        c.arg("-q");
        c.spawn().unwrap()
    };
    let wait_for = |n: usize| {
        let started = std::time::Instant::now();
        while records(&rec).len() < n {
            assert!(started.elapsed().as_secs() < 120, "not {n} records after 2 minutes");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    };
    // SIGTERM: the item in flight is finished and recorded, then the batch stops (exit 130).
    let mut child = spawn();
    wait_for(1);
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let stopped = records(&rec).len();
    assert!((1..12).contains(&stopped), "{stopped} records after SIGTERM");
    // SIGKILL, with no chance to clean up, once two more items are recorded.
    let mut child = spawn();
    wait_for(stopped + 2);
    child.kill().unwrap();
    child.wait().unwrap();
    let first = records(&rec);
    assert!(
        first.len() < 12,
        "the batch finished before the kill: make the items slower"
    );
    let stamp = |r: &Record| {
        std::fs::metadata(dir.join("out").join(&r.outputs[0]))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before: Vec<_> = first.iter().map(stamp).collect();
    let out = batch_in(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains(&format!("{} done before", first.len())), "{said}");
    let all = records(&rec);
    assert_eq!(all.len(), 12);
    assert!(all.iter().all(|r| r.status == "ok"));
    // Finished items were not rendered again, and each item has exactly one ok line.
    for (r, t) in first.iter().zip(before) {
        assert_eq!(stamp(r), t, "{} was redone", r.name);
    }
    let text = std::fs::read_to_string(&rec).unwrap();
    for k in 0..12 {
        let ok = text
            .lines()
            .filter(|l| l.contains(&format!("\"name\":\"t{k}\"")) && l.contains("\"ok\""))
            .count();
        assert_eq!(ok, 1, "t{k}: {ok} ok records");
    }
}

#[test]
fn two_shards_merged_equal_one_unsharded_run() {
    let whole = folder("batch-whole", MIXED);
    let split = folder("batch-split", MIXED);
    let run = |dir: &Path, shard: Option<&str>| {
        let mut c = batch_in(dir);
        c.arg("-q");
        if let Some(s) = shard {
            c.args(["--shard", s]);
        }
        c.output().unwrap().status.code()
    };
    assert_eq!(run(&whole, None), Some(4));
    assert_eq!(run(&split, Some("0/2")), Some(4)); // items 0 and 2: 2 is missing.obj
    assert_eq!(run(&split, Some("1/2")), Some(4)); // items 1 and 3: 1 is bad.obj
    let shards = [
        split.join("out/records-0-of-2.jsonl"),
        split.join("out/records-1-of-2.jsonl"),
    ];
    // One shard alone does not cover the manifest.
    let out = ashade()
        .arg("batch")
        .arg(split.join("m.jsonl"))
        .arg("--merge")
        .arg(&shards[0])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("missing items 1 (bad), 3 (passes)"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = batch_in(&split).arg("--merge").args(&shards).output().unwrap();
    assert_eq!(out.status.code(), Some(4), "{}", String::from_utf8_lossy(&out.stderr));
    let (a, b) = (
        records(&whole.join("out/records.jsonl")),
        records(&split.join("out/records.jsonl")),
    );
    assert_eq!(untimed(a.clone(), &whole), untimed(b, &split));
    for o in a.iter().flat_map(|r| &r.outputs) {
        let (x, y) = (
            std::fs::read(whole.join("out").join(o)).unwrap(),
            std::fs::read(split.join("out").join(o)).unwrap(),
        );
        assert!(x == y, "{o} differs");
    }
}

#[test]
fn the_shard_comes_from_a_slurm_array_or_an_indexed_job() {
    let dir = folder("batch-env", MIXED);
    let run = |env: &[(&str, &str)], extra: &[&str]| {
        let mut c = batch_in(&dir);
        c.args(["--shard", "auto", "-q"]);
        c.args(extra);
        for k in [
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_COUNT",
            "SLURM_ARRAY_TASK_MIN",
            "JOB_COMPLETION_INDEX",
            "ASHADE_SHARD_COUNT",
        ] {
            c.env_remove(k);
        }
        c.envs(env.iter().copied());
        let out = c.output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
        )
    };
    let (code, err, _) = run(&[], &[]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("SLURM_ARRAY_TASK_ID") && err.contains("JOB_COMPLETION_INDEX"),
        "{err}"
    );
    let (_, err, said) = run(
        &[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("SLURM_ARRAY_TASK_MIN", "3"),
        ],
        &[],
    );
    assert!(err.contains("shard 1/2 from the Slurm job array"), "{err}");
    assert!(said.contains("(1/2)"), "{said}");
    let (code, err, _) = run(&[("JOB_COMPLETION_INDEX", "0")], &[]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--shard-count"), "{err}");
    let (_, err, _) = run(&[("JOB_COMPLETION_INDEX", "1"), ("ASHADE_SHARD_COUNT", "3")], &[]);
    assert!(err.contains("shard 1/3 from the Kubernetes Indexed Job"), "{err}");
    let (_, err, _) = run(&[("JOB_COMPLETION_INDEX", "2")], &["--shard-count", "3"]);
    assert!(err.contains("shard 2/3"), "{err}");
}

/// deploy/slurm.sbatch, run as a Slurm array task would run it, renders its shard and
/// succeeds though an item of the shard fails (that item has its record).
#[test]
fn the_slurm_script_renders_its_task_s_shard() {
    let dir = folder("batch-slurm", MIXED);
    let script = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("deploy/slurm.sbatch");
    let bin = Path::new(env!("CARGO_BIN_EXE_ashade")).parent().unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let out = Command::new("bash")
        .arg(&script)
        .arg(dir.join("m.jsonl"))
        .arg(dir.join("out"))
        .env("PATH", path)
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = records(&dir.join("out/records-1-of-2.jsonl"));
    let names: Vec<&str> = r.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["bad", "passes"], "items 1 and 3");
}

/// The command's flags give defaults over the manifest's `defaults` line; an item's own
/// fields win over both.
#[test]
fn flags_default_every_item_and_items_keep_their_own_fields() {
    let dir = folder(
        "batch-flags",
        &[
            r#"{"defaults": {"size": [20, 10], "modes": ["flat"]}}"#,
            r#"{"asset": "teapot.obj"}"#,
            r#"{"asset": "teapot.obj", "name": "own", "modes": ["gooch"], "size": [30, 20]}"#,
        ],
    );
    let out = batch_in(&dir)
        .args([
            "--size",
            "40x30",
            "--modes",
            "phong,gouraud",
            "--output",
            "{name}-{mode}.png",
            "-q",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = records(&dir.join("out/records.jsonl"));
    assert_eq!(r[0].outputs, ["teapot-phong.png", "teapot-gouraud.png"]);
    assert_eq!(r[1].outputs, ["own-gooch.png"]);
    let size = |o: &str| image::image_dimensions(dir.join("out").join(o)).unwrap();
    assert_eq!((size("teapot-phong.png"), size("own-gooch.png")), ((40, 30), (30, 20)));
}

/// docs/batch.md's rerun rule: an item whose last record is ok and whose files all exist is
/// skipped; one whose file is gone is redone, and so is a failed one (its asset since fixed).
#[test]
fn a_rerun_redoes_an_item_whose_file_is_gone_and_every_failed_one() {
    let dir = folder(
        "batch-rerun",
        &[
            r#"{"defaults": {"size": [32, 24], "modes": ["flat"]}}"#,
            r#"{"asset": "teapot.obj", "name": "kept"}"#,
            r#"{"asset": "teapot.obj", "name": "lost"}"#,
            r#"{"asset": "bad.obj"}"#,
        ],
    );
    assert_eq!(batch_in(&dir).arg("-q").status().unwrap().code(), Some(4));
    let out = dir.join("out");
    let stamp = |o: &str| std::fs::metadata(out.join(o)).unwrap().modified().unwrap();
    let kept = stamp("kept/flat-0.png");
    std::fs::remove_file(out.join("lost/flat-0.png")).unwrap();
    std::fs::write(dir.join("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let again = batch_in(&dir).output().unwrap();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let said = String::from_utf8_lossy(&again.stdout);
    assert!(said.contains("1 done before"), "only `kept` is skipped: {said}");
    assert_eq!(stamp("kept/flat-0.png"), kept, "kept was rendered again");
    assert!(out.join("lost/flat-0.png").is_file(), "lost was not redone");
    let r = records(&out.join("records.jsonl"));
    assert_eq!(
        r.iter().map(|r| r.status.as_str()).collect::<Vec<_>>(),
        ["ok", "ok", "ok"],
        "each item's last record"
    );
}

/// A merge refuses records that cover an item twice, naming the items; a manifest stops
/// before it starts at a repeated name or an unknown field, naming the line; a pattern's
/// unknown placeholder fails its item alone, naming the placeholder.
#[test]
fn merge_refuses_an_item_twice_and_bad_lines_and_patterns_are_named() {
    let dir = folder("batch-refusals", MIXED);
    for shard in ["0/2", "1/2"] {
        assert_eq!(
            batch_in(&dir).args(["-q", "--shard", shard]).status().unwrap().code(),
            Some(4)
        );
    }
    let (zero, one) = (
        dir.join("out/records-0-of-2.jsonl"),
        dir.join("out/records-1-of-2.jsonl"),
    );
    let merged = batch_in(&dir)
        .arg("--merge")
        .args([&zero, &one, &zero])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&merged.stderr);
    assert_eq!(merged.status.code(), Some(2), "{err}");
    // Shard 0 of 2 holds items 0 and 2 (k mod 2 = 0).
    assert!(err.contains("missing items none; recorded twice [0, 2]"), "{err}");
    assert!(!dir.join("out/records.jsonl").exists(), "a refused merge wrote records");
    let refused = |name: &str, lines: &[&str]| {
        std::fs::write(dir.join(name), lines.join("\n")).unwrap();
        let out = ashade()
            .arg("batch")
            .arg(dir.join(name))
            .arg("--out")
            .arg(dir.join("x"))
            .output()
            .unwrap();
        (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let (code, err) = refused(
        "twice.jsonl",
        &[
            r#"{"asset": "teapot.obj"}"#,
            r#"{"asset": "bad.obj", "name": "teapot"}"#,
        ],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("line 2") && err.contains("teapot"), "{err}");
    let (code, err) = refused("field.jsonl", &[r#"{"asset": "teapot.obj", "view": 3}"#]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("line 1") && err.contains("unknown field `view`"), "{err}");
    assert!(!dir.join("x").exists(), "a refused manifest started");
    let dir = folder(
        "batch-placeholder",
        &[
            r#"{"asset": "teapot.obj", "size": [32, 24], "output": "{name}-{frame}.png"}"#,
            r#"{"asset": "teapot.obj", "name": "fine", "size": [32, 24]}"#,
        ],
    );
    assert_eq!(batch_in(&dir).arg("-q").status().unwrap().code(), Some(4));
    let r = records(&dir.join("out/records.jsonl"));
    assert_eq!((r[0].status.as_str(), r[1].status.as_str()), ("failed", "ok"));
    assert!(r[0].error.as_ref().unwrap().contains("{frame}"), "{:?}", r[0].error);
}
