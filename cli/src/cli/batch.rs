//! `ashade batch`: a manifest's items on one renderer, or the merge of shards' records.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use ashade::batch::{self, BatchOptions, Manifest};
use ashade::sequence::Shard;

use super::args::BatchArgs;
use super::progress::Progress;

/// Exit code when an item failed (each has its record).
const ITEM_FAILED: u8 = 4;
/// Exit code when a signal stopped the batch (the finished items have their records).
const INTERRUPTED: u8 = 130;

pub fn batch(args: &BatchArgs) -> anyhow::Result<u8> {
    let manifest = Manifest::load_with(&args.manifest, Some(defaults(args)))?;
    if !args.merge.is_empty() {
        return merge(args, &manifest);
    }
    let shard = match args.shard.as_deref() {
        None => Shard::ALL,
        Some("auto") => {
            let (shard, from) = batch::shard_from_env(args.shard_count)?;
            eprintln!("shard {}/{} from the {from}'s environment", shard.index, shard.count);
            shard
        }
        Some(s) => Shard::parse(s)?,
    };
    let records = args.records.clone().unwrap_or_else(|| match shard.count {
        1 => args.out.join("records.jsonl"),
        n => args.out.join(format!("records-{}-of-{n}.jsonl", shard.index)),
    });
    let mut desc = ashade::RendererDesc::from_env();
    if let Some(d) = &args.device {
        desc.device = ashade::vk::DeviceSelector::parse(d.trim());
    }
    let mut renderer = ashade::Renderer::new(&desc)?;
    // Ctrl-C or SIGTERM: finish the item in flight, record it, and stop.
    let stop = Arc::new(AtomicBool::new(false));
    {
        let flag = stop.clone();
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let options = BatchOptions {
        shard,
        items: None,
        out: &args.out,
        records: &records,
        stop: Some(&stop),
        compression: ashade::PngCompression::default(),
    };
    let progress = Progress::new(args.quiet);
    let (mut failed, mut rendered) = (0, 0);
    let mut report = |done: usize, total: usize, r: &batch::Record| {
        failed += (r.status != "ok") as usize;
        rendered += 1;
        let rate = rendered as f64 / progress.seconds();
        let eta = (total - done) as f64 / rate.max(1e-9);
        let what = match &r.error {
            Some(e) => format!("{} failed: {e}", r.name),
            None => format!("{} ok", r.name),
        };
        progress.update(
            done,
            total,
            &format!("items, {rate:.1}/s, eta {eta:.0} s, {failed} failed; {what}"),
        );
    };
    let s = batch::run(&mut renderer, &manifest, options, &mut report)?;
    progress.finish();
    say!(
        "batch {}: {} items in this shard ({}/{}): {} ok, {} failed, {} done before; {:.1} s, {:.2} items/s; records in {}",
        manifest.path.display(),
        s.items,
        shard.index,
        shard.count,
        s.ok,
        s.failed,
        s.skipped,
        s.seconds,
        (s.ok + s.failed) as f64 / s.seconds.max(1e-9),
        records.display()
    );
    Ok(match (s.interrupted, s.failed) {
        (true, _) => INTERRUPTED,
        (false, 0) => 0,
        _ => ITEM_FAILED,
    })
}

/// The item fields the command's flags give, as the manifest's JSON would.
fn defaults(args: &BatchArgs) -> serde_json::Value {
    let mut d = serde_json::Map::new();
    if let Some((w, h)) = args.size {
        d.insert("size".into(), serde_json::json!([w, h]));
    }
    if !args.modes.is_empty() {
        d.insert("modes".into(), serde_json::json!(args.modes));
    }
    if let Some(v) = args.views {
        d.insert("views".into(), v.into());
    }
    if let Some(n) = args.samples {
        d.insert("samples".into(), n.into());
    }
    if !args.passes.is_empty() {
        let names: Vec<String> = (args.passes.iter())
            .filter_map(|p| clap::ValueEnum::to_possible_value(p).map(|v| v.get_name().to_string()))
            .collect();
        d.insert("passes".into(), serde_json::json!(names));
    }
    if let Some(o) = &args.output {
        d.insert("output".into(), o.clone().into());
    }
    serde_json::Value::Object(d)
}

/// `--merge`: the shards' records joined into `--records`, every item exactly once.
fn merge(args: &BatchArgs, manifest: &Manifest) -> anyhow::Result<u8> {
    let merged = batch::merge(manifest, &args.merge)?;
    let out = args.records.clone().unwrap_or_else(|| args.out.join("records.jsonl"));
    batch::save_records(&out, &merged)?;
    let failed = merged.iter().filter(|r| r.status != "ok").count();
    say!(
        "merged {} records ({} failed) from {} files into {}",
        merged.len(),
        failed,
        args.merge.len(),
        out.display()
    );
    Ok(if failed > 0 { ITEM_FAILED } else { 0 })
}
