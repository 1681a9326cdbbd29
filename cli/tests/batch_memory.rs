//! A renderer's resident memory over a long batch, in a test binary of its own: the figure is
//! the process's, so no other test may allocate beside it.

#[path = "../../tests/common/mod.rs"]
mod common;

use std::path::Path;

use ashade::batch::{self, BatchOptions, Manifest, Record};

/// One renderer over a long batch: its pipelines, samplers and allocator blocks are reused
/// and each item's meshes released, so resident memory stays flat after the first items.
#[test]
fn resident_memory_stays_flat_over_a_long_batch() {
    let lines: Vec<String> = (0..150)
        .map(|k| format!(r#"{{"asset": "s.toml", "name": "s{k}", "modes": ["phong"]}}"#))
        .collect();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("batch-memory");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("m.jsonl"), lines.join("\n")).unwrap();
    std::fs::write(
        dir.join("s.toml"),
        "[output]\nsize = [32, 32]\n[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n\
         [[object]]\nmesh = \"sphere\"\nstacks = 32\n",
    )
    .unwrap();
    let rss_kb = || {
        let status = std::fs::read_to_string("/proc/self/status").unwrap();
        let line = status.lines().find(|l| l.starts_with("VmRSS")).unwrap();
        line.split_whitespace().nth(1).unwrap().parse::<u64>().unwrap()
    };
    let manifest = Manifest::load(&dir.join("m.jsonl")).unwrap();
    let mut r = common::renderer();
    let (out, rec) = (dir.join("out"), dir.join("out/records.jsonl"));
    let options = BatchOptions {
        shard: ashade::sequence::Shard::ALL,
        items: None,
        out: &out,
        records: &rec,
        stop: None,
        compression: ashade::PngCompression::default(),
    };
    let mut marks = Vec::new();
    let mut progress = |done: usize, _: usize, _: &Record| {
        if done == 30 || done == 150 {
            marks.push(rss_kb());
        }
    };
    let s = batch::run(&mut r, &manifest, options, &mut progress).unwrap();
    assert_eq!((s.ok, s.failed), (150, 0));
    let growth = marks[1] as i64 - marks[0] as i64;
    println!("resident memory from item 30 to 150: {:+} KiB", growth);
    assert!(growth < 2048, "resident memory grew by {growth} KiB over 120 items");
    common::assert_clean(r);
}
