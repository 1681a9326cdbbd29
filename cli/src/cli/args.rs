//! The command line, as clap parses it: every option's `--help` text is its doc comment.

use std::path::PathBuf;

use ashade::scene::parse_size;
use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "ashade",
    version,
    about = "Offscreen Vulkan renderer for the classic shading models (flat, Gouraud, Phong, Blinn-Phong, textured, Gooch)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Render a scene file, an OBJ, or the built-in canonical sphere to a PNG.
    Render(RenderArgs),
    /// List the Vulkan devices and whether each can be used.
    Devices(DeviceArgs),
    /// Compare two PNGs: max, RMSE, PSNR, FLIP mean; exit 3 when past a threshold.
    Compare(CompareArgs),
    /// Measure time and error of every mode over tessellation, MSAA and output size against
    /// the exact sphere; writes bench.csv, bench.md and bench-<size>.png.
    Bench(BenchArgs),
    /// Run the conformance suite on a Vulkan device against the f64 reference: one line per
    /// case (Pass, Fail, NotSupported), the images of each failure, a JUnit report; exit 3
    /// when a case fails.
    Conform(ConformArgs),
    /// Render a JSONL manifest of assets with one renderer: a record per item in a results
    /// JSONL, resumable, shardable for job arrays; exit 4 when an item failed.
    Batch(BatchArgs),
}

#[derive(Args)]
pub struct BatchArgs {
    /// The manifest: one JSON object per line (see docs/batch.md).
    pub manifest: PathBuf,
    /// Folder the outputs go under.
    #[arg(long, default_value = "batch-out", value_name = "DIR")]
    pub out: PathBuf,
    /// The records file [default: DIR/records.jsonl, or DIR/records-I-of-N.jsonl for a shard].
    #[arg(long, value_name = "FILE")]
    pub records: Option<PathBuf>,
    /// Render only the items k with k mod n = i; `auto` reads the shard from a Slurm job
    /// array's or a Kubernetes Indexed Job's environment.
    #[arg(long, value_name = "i/n|auto")]
    pub shard: Option<String>,
    /// With `--shard auto` under a Kubernetes Indexed Job: the number of shards (its
    /// completions; also ASHADE_SHARD_COUNT).
    #[arg(long, value_name = "N")]
    pub shard_count: Option<u32>,
    /// Instead of rendering: join these shards' records into --records, checking that every
    /// item is recorded exactly once.
    #[arg(long, value_name = "RECORDS", num_args = 1..)]
    pub merge: Vec<PathBuf>,
    /// Vulkan device: an index or a name substring (see `ashade devices`).
    #[arg(long)]
    pub device: Option<String>,
    /// No progress lines.
    #[arg(short, long)]
    pub quiet: bool,
    /// Defaults for every item, over the manifest's `defaults` line and under each item's own
    /// fields: output size.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub size: Option<(u32, u32)>,
    /// Default modes, comma-separated.
    #[arg(long, value_delimiter = ',', value_name = "MODE,...")]
    pub modes: Vec<String>,
    /// Default turntable views.
    #[arg(long, value_name = "N")]
    pub views: Option<u32>,
    /// Default MSAA samples.
    #[arg(long, value_name = "N")]
    pub samples: Option<u32>,
    /// Default passes, comma-separated (color, depth, depth-ray, normal, id).
    #[arg(long, value_enum, value_delimiter = ',', value_name = "PASS,...")]
    pub passes: Vec<ashade::Pass>,
    /// Default output pattern under --out, with {name}, {mode} and {view}.
    #[arg(long, value_name = "PATTERN")]
    pub output: Option<String>,
}

#[derive(Args)]
pub struct ConformArgs {
    /// Vulkan device: an index or a name substring (see `ashade devices`; also ASHADE_DEVICE).
    #[arg(long)]
    pub device: Option<String>,
    /// List the selected cases' names, one per line, and run nothing.
    #[arg(long)]
    pub list: bool,
    /// Only the cases whose name matches this shell glob, e.g. 'matrix.phong.*' or
    /// '*.torus.*'.
    #[arg(long, value_name = "GLOB")]
    pub filter: Option<String>,
    /// Folder for each failure's expected, actual and difference PNGs.
    #[arg(long, default_value = "conform-failures", value_name = "DIR")]
    pub out: PathBuf,
    /// Also write a JUnit XML report here (one testcase per case; NotSupported as skipped).
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Only the cases drawn at these sample counts (1 for the single-sample cases; the MSAA
    /// cases list 2, 4, 8, 16, 32 and 64).
    #[arg(long, value_name = "N", num_args = 1..)]
    pub samples: Vec<u32>,
    /// Turn on the Vulkan validation layer (also ASHADE_VALIDATION=1); any error fails the run.
    #[arg(long)]
    pub validation: bool,
}

#[derive(Args)]
pub struct BenchArgs {
    /// A subset that finishes in a couple of minutes on lavapipe (512x512; 4, 16, 64, 256
    /// stacks; 1 and 4 samples).
    #[arg(long)]
    pub quick: bool,
    /// Instead: shadow maps of 256² to 4096² with 1x1, 3x3 and 5x5 PCF, and no shadows, on
    /// the sphere over a plane at 512x512, against the exact shadows (shadows.csv and .md).
    #[arg(long, conflicts_with = "quick")]
    pub shadows: bool,
    /// Folder for the outputs.
    #[arg(short, long, default_value = "bench")]
    pub out: PathBuf,
    /// Timed frames per configuration (default 15, quick 7).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Vulkan device: an index or a name substring.
    #[arg(long)]
    pub device: Option<String>,
    /// Turn on the validation layer (slows every frame; off by default here).
    #[arg(long)]
    pub validation: bool,
}

#[derive(Args)]
pub struct CompareArgs {
    /// The image under test.
    pub actual: PathBuf,
    /// The reference image.
    pub expected: PathBuf,
    /// Largest per-channel difference allowed, in 8-bit steps, after the position deviation;
    /// past it (any pixel) the command exits 3.
    #[arg(long, value_name = "STEPS")]
    pub threshold: Option<u8>,
    /// With --threshold: how many pixels a feature may move (VK-GL-CTS position deviation).
    #[arg(long, default_value_t = 1, value_name = "PX")]
    pub deviation: u32,
    /// Largest FLIP mean allowed; past it the command exits 3.
    #[arg(long, value_name = "MEAN")]
    pub flip: Option<f64>,
    /// Write the difference image (failed pixels red) here.
    #[arg(long, value_name = "PNG")]
    pub diff: Option<PathBuf>,
}

#[derive(Args)]
pub struct DeviceArgs {
    /// Turn on the Vulkan validation layer (also ASHADE_VALIDATION=1).
    #[arg(long)]
    pub validation: bool,
}

#[derive(Args)]
pub struct RenderArgs {
    /// A scene file (.toml), a mesh (.obj) or a glTF 2.0 scene (.gltf, .glb), the last two framed
    /// automatically. Without it: the built-in canonical scene (unit sphere, 64 stacks, 512x512).
    pub scene: Option<PathBuf>,
    /// Where to write the PNG (default ashade.png); with --turntable a pattern with one {} or
    /// {:0N} for the frame number (default frame-{:04}.png).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Render N frames with the camera orbiting the target about its up axis.
    #[arg(long, value_name = "N")]
    pub turntable: Option<u32>,
    /// Render the frames A..B (B excluded) of the scene's animation (objects' `spin`), with
    /// --turntable also orbiting the camera (period N); -o then takes a frame pattern.
    #[arg(long, value_name = "A..B", value_parser = parse_range)]
    pub frames: Option<(u32, u32)>,
    /// With --turntable or --frames: render only every n-th frame, starting at the i-th (for
    /// array jobs).
    #[arg(long, value_name = "i/n")]
    pub shard: Option<String>,
    /// No progress output.
    #[arg(short, long)]
    pub quiet: bool,
    /// What to change in the scene: size, mode, silhouettes, background, tessellation,
    /// samples, sRGB, exposure (the library's own group of flags).
    #[command(flatten)]
    pub overrides: ashade::scene::Overrides,
    /// An error budget, RMSE in [0, 1] against the exact surface (for an OBJ mesh, its full
    /// mesh): renders at the cheapest tessellation, level of detail and sample count predicted
    /// within it (says so when the device cannot reach it). Spheres and tori by the error
    /// model; an OBJ mesh's levels are first measured on two thumbnails of the view (seconds
    /// for a large mesh, once per render). --explain shows the choice.
    #[arg(long, value_name = "E", conflicts_with = "samples")]
    pub max_error: Option<f64>,
    /// Write the colour as the unclamped linear c, 32-bit float: an OpenEXR file (R, G, B)
    /// at OUTPUT with the extension .exr, instead of the PNG.
    #[arg(long, conflicts_with = "srgb")]
    pub float: bool,
    /// Vulkan device: an index or a name substring (see `ashade devices`).
    #[arg(long)]
    pub device: Option<String>,
    /// Turn on the Vulkan validation layer (also ASHADE_VALIDATION=1).
    #[arg(long)]
    pub validation: bool,
    /// Let a scene, OBJ or MTL name files outside its own folder.
    #[arg(long)]
    pub allow_outside_paths: bool,
    /// View a glTF scene through its camera of this name or index (default: its first; a file
    /// without cameras is framed automatically).
    #[arg(long, value_name = "NAME|INDEX")]
    pub camera: Option<String>,
    /// Play a glTF scene's animation of this name or index with --frames (default: its first).
    #[arg(long, value_name = "NAME|INDEX")]
    pub animation: Option<String>,
    /// Frames per second at which --frames samples a glTF animation.
    #[arg(long, default_value_t = 30.0, value_name = "FPS")]
    pub fps: f64,
    /// Print the render plan — pipelines, vertex layouts, buffers and their sizes, memory in
    /// total, what each object culls and why — instead of rendering.
    #[arg(long)]
    pub explain: bool,
    /// PNG compression: encode time against file size (see docs/bench/README.md).
    #[arg(long, value_enum, default_value_t)]
    pub png_compression: ashade::PngCompression,
    /// Vertex normals: f32, or oct16 (octahedral, 2x16 bits: 8 bytes less per vertex; within
    /// 1/255 of f32 on the canonical sphere, see docs/bench/ab.md).
    #[arg(long, value_enum, default_value_t)]
    pub normals: ashade::NormalFormat,
    /// Print how long each stage took, one line each: instance, device, pipelines, mesh build,
    /// adjacency, upload, first frame on the device, readback, encode, write.
    #[arg(long)]
    pub timings: bool,
    /// The passes to write, comma-separated, all from one draw (single frames only; with
    /// --samples, normal is resolved, depth and id are one sample's): `color` (the PNG at -o); `depth`, each pixel's distance along the view
    /// axis, +inf on the background (OUTPUT-depth.exr, 32-bit float channel Z); `depth-ray`,
    /// the distance from the eye along the pixel's ray (OUTPUT-depth-ray.exr, Z); `normal`, the
    /// shading normal in world space, 0 on the background (OUTPUT-normal.exr, float R, G, B
    /// = x, y, z); `id`, the object's index in the scene (OUTPUT-id.png, 16-bit grey,
    /// background 65535; OUTPUT-id.exr, 32-bit unsigned channel `id`, when an index is
    /// 65535 or more).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "color",
        value_name = "PASS,..."
    )]
    pub passes: Vec<ashade::Pass>,
}

pub fn parse_range(s: &str) -> Result<(u32, u32), String> {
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

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    /// Every subcommand and every option of the command line, read from clap's own
    /// definition, has its help text, and every option of `render` and `batch` is in the
    /// README or the page of docs/ that explains it.
    #[test]
    fn every_flag_is_documented() {
        let root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
        let read = |p: &str| std::fs::read_to_string(root.join(p)).unwrap_or_default();
        let docs = [
            "README.md",
            "docs/passes.md",
            "docs/batch.md",
            "docs/sequences.md",
            "docs/gltf.md",
            "docs/scene-format.md",
        ]
        .map(read)
        .concat();
        let cli = super::Cli::command();
        let mut checked = 0;
        for sub in cli.get_subcommands() {
            assert!(sub.get_about().is_some(), "{} has no help", sub.get_name());
            for arg in sub.get_arguments() {
                let name = arg
                    .get_long()
                    .map_or_else(|| arg.get_id().to_string(), |l| format!("--{l}"));
                assert!(arg.get_help().is_some(), "{} {name} has no help", sub.get_name());
                let user_facing = ["render", "batch"].contains(&sub.get_name()) && arg.get_long().is_some();
                if user_facing {
                    assert!(docs.contains(&name), "{} {name} is in no page", sub.get_name());
                    checked += 1;
                }
            }
        }
        assert!(checked > 40, "only {checked} options of render and batch found");
    }
}
