//! Batches: many assets rendered by one renderer from a JSONL manifest, each item ending in
//! exactly one record, resumable, and split into shards for job arrays.
//!
//! The manifest holds one JSON object per line. An optional first line `{"defaults": {...}}`
//! gives any field for every item; each other line is an item:
//!
//! ```json
//! {"defaults": {"size": [256, 256], "modes": ["phong"], "output": "{name}/{mode}-{view}.png"}}
//! {"asset": "models/teapot.obj", "views": 8}
//! {"asset": "scenes/spot.toml", "name": "spot", "modes": ["flat", "gooch"], "passes": ["color", "depth"]}
//! ```
//!
//! `asset` (OBJ, glTF or TOML; relative to the manifest's folder) is required; `name`
//! (default: the file's stem) must be unique, as it names the outputs; `views` is a turntable
//! of that many views around the scene's camera (default 1: the camera itself), `cameras` a
//! list of explicit `{"eye", "target", "up", "fov_y"}` views before them; `modes` (default:
//! the scene's own shading, named `scene`), `size`, `samples`, `passes` (default colour) and
//! `output`, a path under the output folder with `{name}`, `{mode}` and `{view}` (or
//! `{view:0N}`; the pattern language of [`crate::paths::expand`]), and
//! `max_error`, an error budget over the scene's own (see [`crate::budget`]), and `shadows`
//! (true or false over the scene's own) and `shadow_map` (texels a side; turns them on).
//!
//! A record is one JSON line per item: `{"item", "name", "status": "ok", "outputs",
//! "triangles", "seconds"}` or `{"item", "name", "status": "failed", "error"}`. Records are
//! appended, each after its item's files are written whole, so a batch stopped at any moment
//! keeps every finished item's record; a rerun skips an item whose last record is `ok` and
//! whose outputs all exist, and redoes the rest.

use std::collections::{HashMap, HashSet};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::passes::{write_passes, Pass};
use crate::scene::Camera;
use crate::sequence::Shard;
use crate::shading::Preset;
use crate::{Error, PngCompression, Renderer, Result, Scene};

/// An item's fields as a manifest line gives them (every one optional in `defaults`).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Fields {
    asset: Option<PathBuf>,
    name: Option<String>,
    views: Option<u32>,
    cameras: Option<Vec<CameraFields>>,
    modes: Option<Vec<String>>,
    size: Option<[u32; 2]>,
    samples: Option<u32>,
    passes: Option<Vec<Pass>>,
    output: Option<String>,
    max_error: Option<f64>,
    /// Shadow maps on or off over the asset's own.
    shadows: Option<bool>,
    /// The shadow maps' texels a side (turns them on).
    shadow_map: Option<u32>,
}

/// An explicit view.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFields {
    eye: [f64; 3],
    target: [f64; 3],
    up: Option<[f64; 3]>,
    fov_y: Option<f64>,
}

impl Fields {
    /// `self`'s fields where given, else `d`'s.
    fn or(self, d: &Fields) -> Fields {
        Fields {
            asset: self.asset.or_else(|| d.asset.clone()),
            name: self.name.or_else(|| d.name.clone()),
            views: self.views.or(d.views),
            cameras: self.cameras.or_else(|| d.cameras.clone()),
            modes: self.modes.or_else(|| d.modes.clone()),
            size: self.size.or(d.size),
            samples: self.samples.or(d.samples),
            passes: self.passes.or_else(|| d.passes.clone()),
            output: self.output.or_else(|| d.output.clone()),
            max_error: self.max_error.or(d.max_error),
            shadows: self.shadows.or(d.shadows),
            shadow_map: self.shadow_map.or(d.shadow_map),
        }
    }
}

/// One item of a manifest, resolved.
#[derive(Clone, Debug)]
pub struct Item {
    /// Its number in the manifest, 0-based, headers not counted: what shards split by.
    pub index: usize,
    /// Names its outputs; unique in the manifest.
    pub name: String,
    /// The asset, relative to the working folder.
    pub asset: PathBuf,
    fields: Fields,
}

/// A manifest, read and checked.
#[derive(Clone, Debug)]
pub struct Manifest {
    /// Its path, for messages.
    pub path: PathBuf,
    /// The items, in order.
    pub items: Vec<Item>,
}

impl Manifest {
    /// Reads a JSONL manifest; errors name its line.
    pub fn load(path: &Path) -> Result<Manifest> {
        Manifest::load_with(path, None)
    }

    /// [`Manifest::load`] with `defaults` (a JSON object of item fields, the command line's)
    /// over the manifest's own `defaults` line, under each item's fields.
    pub fn load_with(path: &Path, defaults: Option<serde_json::Value>) -> Result<Manifest> {
        let given: Fields = match defaults {
            Some(v) => serde_json::from_value(v).map_err(|e| Error::limit("batch defaults", e, "item fields"))?,
            None => Fields::default(),
        };
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let at = |line: usize, message: String| Error::Scene {
            path: Some(path.to_path_buf()),
            message: format!("line {line}: {message}"),
        };
        let folder = path.parent().unwrap_or(Path::new(""));
        let (mut defaults, mut items, mut names) = (Fields::default(), Vec::new(), HashMap::new());
        for (i, line) in text.lines().enumerate() {
            let n = i + 1;
            if line.trim().is_empty() {
                continue;
            }
            let value: serde_json::Value = serde_json::from_str(line).map_err(|e| at(n, e.to_string()))?;
            if let Some(d) = value.get("defaults") {
                if !items.is_empty() || value.as_object().is_some_and(|o| o.len() != 1) {
                    return Err(at(n, "`defaults` goes alone on the first line".into()));
                }
                defaults = serde_json::from_value::<Fields>(d.clone()).map_err(|e| at(n, format!("defaults: {e}")))?;
                continue;
            }
            let fields = serde_json::from_value::<Fields>(value)
                .map_err(|e| at(n, e.to_string()))?
                .or(&given.clone().or(&defaults));
            let asset = fields
                .asset
                .clone()
                .ok_or_else(|| at(n, "an item needs an `asset`".into()))?;
            let name = fields.name.clone().unwrap_or_else(|| {
                asset
                    .file_stem()
                    .map_or_else(|| format!("item-{}", items.len()), |s| s.to_string_lossy().into_owned())
            });
            if let Some(first) = names.insert(name.clone(), n) {
                return Err(at(
                    n,
                    format!("name {name:?} is line {first}'s too; give each item its own"),
                ));
            }
            items.push(Item {
                index: items.len(),
                name,
                asset: folder.join(asset),
                fields,
            });
        }
        Ok(Manifest {
            path: path.to_path_buf(),
            items,
        })
    }
}

/// How an item ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The item's number in the manifest.
    pub item: usize,
    /// Its name.
    pub name: String,
    /// `ok` or `failed`.
    pub status: String,
    /// The files written, relative to the output folder (ok).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outputs: Vec<String>,
    /// Triangles drawn per image (ok).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub triangles: Option<usize>,
    /// Wall time of the item.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
    /// The one-line error (failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl Record {
    /// Whether the item is finished: recorded ok with every output present under `out`.
    fn complete(&self, out: &Path) -> bool {
        self.status == "ok" && self.outputs.iter().all(|o| out.join(o).is_file())
    }
}

/// Reads records, the last per item winning; a torn last line (a batch killed mid-write) is
/// ignored, any other bad line is an error.
pub fn read_records(path: &Path) -> Result<HashMap<usize, Record>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(HashMap::new()),
        Err(source) => {
            return Err(Error::Io {
                path: path.to_path_buf(),
                source,
            })
        }
    };
    let mut records = HashMap::new();
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        match serde_json::from_str::<Record>(line) {
            Ok(r) => {
                records.insert(r.item, r);
            }
            Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => {}
            Err(e) => {
                return Err(Error::Scene {
                    path: Some(path.to_path_buf()),
                    message: format!("line {}: not a record ({e})", i + 1),
                })
            }
        }
    }
    Ok(records)
}

/// How a batch runs.
#[derive(Clone, Copy, Debug)]
pub struct BatchOptions<'a> {
    /// Which items this process renders.
    pub shard: Shard,
    /// Of those, only these item numbers (a Ray actor's chunk, say); all when `None`.
    pub items: Option<&'a [usize]>,
    /// The folder outputs go under.
    pub out: &'a Path,
    /// The records file.
    pub records: &'a Path,
    /// Set (by a signal handler) to stop before the next item.
    pub stop: Option<&'a std::sync::atomic::AtomicBool>,
    /// PNG compression.
    pub compression: PngCompression,
}

/// What a batch did.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Items this shard holds.
    pub items: usize,
    /// Rendered now, ok.
    pub ok: usize,
    /// Failed now (each has its record).
    pub failed: usize,
    /// Finished by an earlier run and skipped.
    pub skipped: usize,
    /// Whether it stopped early (`stop`).
    pub interrupted: bool,
    /// Wall time.
    pub seconds: f64,
}

/// One finished item, for progress: (done so far, of, its record).
pub type Progress<'a> = dyn FnMut(usize, usize, &Record) + 'a;

/// Runs this shard's items of `manifest` on `renderer`, appending a record per item to
/// `options.records`; `progress` hears of each.
pub fn run(
    renderer: &mut Renderer,
    manifest: &Manifest,
    options: BatchOptions,
    progress: &mut Progress,
) -> Result<Summary> {
    let started = Instant::now();
    let earlier = read_records(options.records)?;
    let mine: Vec<&Item> = (manifest.items.iter())
        .filter(|it| it.index as u32 % options.shard.count == options.shard.index)
        .filter(|it| options.items.is_none_or(|only| only.contains(&it.index)))
        .collect();
    let mut summary = Summary {
        items: mine.len(),
        ..Default::default()
    };
    let io = |source| Error::Io {
        path: options.records.to_path_buf(),
        source,
    };
    if let Some(parent) = options.records.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(io)?;
    }
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(options.records)
        .map_err(io)?;
    let mut done = 0;
    for item in mine {
        if earlier.get(&item.index).is_some_and(|r| r.complete(options.out)) {
            summary.skipped += 1;
            done += 1;
            continue;
        }
        if options
            .stop
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
        {
            summary.interrupted = true;
            break;
        }
        let t = Instant::now();
        let record = match render_item(renderer, item, options) {
            Ok((outputs, triangles)) => {
                summary.ok += 1;
                Record {
                    item: item.index,
                    name: item.name.clone(),
                    status: "ok".into(),
                    outputs,
                    triangles: Some(triangles),
                    seconds: Some(t.elapsed().as_secs_f64()),
                    error: None,
                }
            }
            Err(e) if e.is_input() || matches!(e, Error::Unsupported(_)) => {
                summary.failed += 1;
                Record {
                    item: item.index,
                    name: item.name.clone(),
                    status: "failed".into(),
                    outputs: Vec::new(),
                    triangles: None,
                    seconds: None,
                    error: Some(e.to_string()),
                }
            }
            // The device failed: no item after this one would fare better.
            Err(e) => return Err(e),
        };
        let mut line = serde_json::to_string(&record).map_err(|e| Error::Internal(e.to_string()))?;
        line.push('\n');
        file.write_all(line.as_bytes()).map_err(io)?;
        file.sync_data().map_err(io)?;
        done += 1;
        progress(done, summary.items, &record);
    }
    summary.seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}

/// Renders every view of every mode of `item`; its outputs relative to `options.out`, and the
/// triangles the largest of its images drew (modes may budget differently).
fn render_item(renderer: &mut Renderer, item: &Item, options: BatchOptions) -> Result<(Vec<String>, usize)> {
    let f = &item.fields;
    let mut base = Scene::open(&item.asset, false)?;
    if let Some([w, h]) = f.size {
        base.size = (w, h);
    }
    if let Some(n) = f.samples {
        base.samples = n;
    }
    if let Some(e) = f.max_error {
        base.max_error = Some(e);
    }
    base.apply(&crate::scene::Overrides {
        shadows: f.shadows == Some(true),
        shadow_map: f.shadow_map,
        ..Default::default()
    })?;
    if f.shadows == Some(false) {
        base.shadows = None;
    }
    let views = f.views.unwrap_or(1);
    if views == 0 && f.cameras.as_ref().is_none_or(Vec::is_empty) {
        return Err(Error::limit("views", 0, "at least 1, or some cameras"));
    }
    let mut cameras: Vec<Camera> = (f.cameras.iter().flatten())
        .map(|c| {
            let d = Camera::look_at(DVec3::from_array(c.eye), DVec3::from_array(c.target));
            Camera {
                up: c.up.map_or(d.up, DVec3::from_array),
                fov_y_deg: c.fov_y.unwrap_or(d.fov_y_deg),
                near: base.camera.near,
                far: base.camera.far,
                ..d
            }
        })
        .collect();
    cameras.extend((0..views).map(|k| base.camera.orbit(k, views)));
    let modes: Vec<(&str, Option<Preset>)> = match &f.modes {
        Some(m) => (m.iter())
            .map(|m| {
                Ok((
                    m.as_str(),
                    Some(crate::shading::parse_name("mode", m).map_err(|e| Error::limit("mode", m, e))?),
                ))
            })
            .collect::<Result<_>>()?,
        None => vec![("scene", None)],
    };
    let passes = f.passes.clone().unwrap_or_else(|| vec![Pass::Color]);
    let pattern = f.output.as_deref().unwrap_or("{name}/{mode}-{view}.png");
    let (mut outputs, mut triangles) = (Vec::new(), 0);
    for (mode_name, mode) in modes {
        let mut scene = base.clone();
        if let Some(m) = mode {
            scene.set_preset(m);
        }
        // The scene's error budget, if any, is chosen for its own camera, as `ashade render`
        // chooses it, and kept for every view.
        let prepare = crate::PrepareOptions {
            draw: Pass::draw_options(&passes),
            ..Default::default()
        };
        let mut prepared = renderer.prepare_with(&scene, prepare)?;
        triangles = triangles.max(prepared.triangles());
        for (v, camera) in cameras.iter().enumerate() {
            scene.camera = *camera;
            renderer.update(&mut prepared, &scene)?;
            let frame = renderer.draw_with(&prepared, Pass::draw_options(&passes))?;
            use crate::paths::{expand, Field};
            let fields = [
                ("name", Field::Text(&item.name)),
                ("mode", Field::Text(mode_name)),
                ("view", Field::Number(v as u64)),
            ];
            let rel = expand(pattern, &fields)?;
            let path = options.out.join(&rel);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).map_err(|source| Error::Io {
                    path: parent.to_path_buf(),
                    source,
                })?;
            }
            let written = write_passes(&frame, camera, &path, &passes, false, options.compression)?;
            for file in written.files {
                let rel = file.strip_prefix(options.out).unwrap_or(&file);
                outputs.push(rel.to_string_lossy().into_owned());
            }
        }
    }
    Ok((outputs, triangles))
}

/// Joins the records of several shards: every item of `manifest` must be recorded exactly
/// once across them. Gives the records in item order, or an error listing what is missing
/// or recorded twice.
pub fn merge(manifest: &Manifest, files: &[PathBuf]) -> Result<Vec<Record>> {
    let mut all: HashMap<usize, Record> = HashMap::new();
    let mut twice = HashSet::new();
    for f in files {
        for (k, r) in read_records(f)? {
            if all.insert(k, r).is_some() {
                twice.insert(k);
            }
        }
    }
    let missing: Vec<String> = (manifest.items.iter())
        .filter(|it| !all.contains_key(&it.index))
        .map(|it| format!("{} ({})", it.index, it.name))
        .collect();
    if !missing.is_empty() || !twice.is_empty() {
        let mut twice: Vec<usize> = twice.into_iter().collect();
        twice.sort();
        return Err(Error::Scene {
            path: Some(manifest.path.clone()),
            message: format!(
                "the records do not cover the manifest once: missing items {}; recorded twice {:?}",
                if missing.is_empty() {
                    "none".into()
                } else {
                    missing.join(", ")
                },
                twice
            ),
        });
    }
    let mut records: Vec<Record> = all.into_values().collect();
    records.sort_by_key(|r| r.item);
    Ok(records)
}

/// Writes `records` as JSONL to `path`, whole or not at all.
pub fn save_records(path: &Path, records: &[Record]) -> Result<()> {
    let mut text = String::new();
    for r in records {
        text.push_str(&serde_json::to_string(r).map_err(|e| Error::Internal(e.to_string()))?);
        text.push('\n');
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|source| Error::Io {
            path: parent.to_path_buf(),
            source,
        })?;
    }
    crate::frame::write_whole(path, text.as_bytes())
}

/// The shard a job array gives this process: Slurm's `SLURM_ARRAY_TASK_ID`,
/// `SLURM_ARRAY_TASK_COUNT` and `SLURM_ARRAY_TASK_MIN`, or a Kubernetes Indexed Job's
/// `JOB_COMPLETION_INDEX` with the count from `count` (the `--shard-count` flag) or
/// `ASHADE_SHARD_COUNT`. Says which it used.
pub fn shard_from_env(count: Option<u32>) -> Result<(Shard, &'static str)> {
    let var = |k: &str| std::env::var(k).ok();
    let number = |k: &str, v: String| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| Error::limit(k.to_string(), v, "a whole number"))
    };
    if let (Some(id), Some(n)) = (var("SLURM_ARRAY_TASK_ID"), var("SLURM_ARRAY_TASK_COUNT")) {
        let min = var("SLURM_ARRAY_TASK_MIN").map_or(Ok(0), |m| number("SLURM_ARRAY_TASK_MIN", m))?;
        let (id, n) = (number("SLURM_ARRAY_TASK_ID", id)?, number("SLURM_ARRAY_TASK_COUNT", n)?);
        let shard = Shard::parse(&format!("{}/{n}", id.wrapping_sub(min)))?;
        return Ok((shard, "Slurm job array"));
    }
    if let Some(index) = var("JOB_COMPLETION_INDEX") {
        let n = match count {
            Some(n) => n,
            None => var("ASHADE_SHARD_COUNT")
                .map(|v| number("ASHADE_SHARD_COUNT", v))
                .transpose()?
                .ok_or_else(|| {
                    Error::limit(
                        "--shard auto",
                        "JOB_COMPLETION_INDEX",
                        "the shard count too: --shard-count N or ASHADE_SHARD_COUNT (the Job's completions)",
                    )
                })?,
        };
        let shard = Shard::parse(&format!("{}/{n}", number("JOB_COMPLETION_INDEX", index)?))?;
        return Ok((shard, "Kubernetes Indexed Job"));
    }
    Err(Error::limit(
        "--shard",
        "auto",
        "a Slurm array (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT) or a Kubernetes Indexed Job \
         (JOB_COMPLETION_INDEX) in the environment, or i/n",
    ))
}
