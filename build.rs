//! Compiles the GLSL in `shaders/` to SPIR-V in `OUT_DIR` with shaderc.
//!
//! Two routes to the same compiler (the shaderc project's), chosen at build time:
//! - default: the `glslc` command, Debian's package `glslc` (found on PATH, or named by the
//!   `GLSLC` environment variable) — installs in seconds;
//! - feature `shaderc-crate`: the `shaderc` crate, built from source (cmake, a C++ compiler,
//!   python3; about 10 minutes on 2 cores, once per target directory).
//!
//! Both get the same options: Vulkan 1.1 target, automatic locations and bindings (GLSL 330
//! has no `layout(location)` on varyings; common.glsl makes the declaration order the same in
//! both stages), performance optimisation, warnings as errors, `#include` from `shaders/`.
//! Every `*.vert` and `*.frag` is compiled once as it is; the mesh shaders once more per
//! interface variant (see `shaders/common.glsl`), the vertex stages again for skinned meshes
//! and again for morphed ones (both included),
//! each again for meshes with vertex colours, all of those again with the output passes, and
//! all again under shadow maps. A compile error fails the build with the
//! compiler's own message, which names the file and line.

use std::path::{Path, PathBuf};

/// Extra variants: (source, output stem, macros).
#[rustfmt::skip]
const VARIANTS: &[(&str, &str, &[&str])] = &[
    // The stages as they are light per pixel; these light per vertex or per face.
    ("mesh.vert", "mesh-uv", &["TEXCOORDS"]),
    ("mesh.vert", "mesh-vertex", &["VERTEX_COLOR"]),
    ("mesh.vert", "mesh-vertex-uv", &["VERTEX_COLOR", "TEXCOORDS"]),
    ("mesh.vert", "mesh-face", &["FACE_DATA"]),
    ("mesh.vert", "mesh-face-uv", &["FACE_DATA", "TEXCOORDS"]),
    ("mesh.vert", "mesh-face-point", &["FACE_DATA", "FACE_POINT"]),
    ("mesh.vert", "mesh-face-point-uv", &["FACE_DATA", "FACE_POINT", "TEXCOORDS"]),
    ("mesh.frag", "mesh-uv", &["TEXCOORDS"]),
    ("mesh.frag", "mesh-vertex", &["VERTEX_COLOR"]),
    ("mesh.frag", "mesh-vertex-uv", &["VERTEX_COLOR", "TEXCOORDS"]),
    ("mesh.frag", "mesh-face", &["FACE_DATA"]),
    ("mesh.frag", "mesh-face-uv", &["FACE_DATA", "TEXCOORDS"]),
    // Shaded per sample: the inputs read at each sample (a flat colour has nothing to gain).
    ("mesh.frag", "mesh-sample", &["PER_SAMPLE"]),
    ("mesh.frag", "mesh-uv-sample", &["TEXCOORDS", "PER_SAMPLE"]),
    ("mesh.frag", "mesh-vertex-sample", &["VERTEX_COLOR", "PER_SAMPLE"]),
    ("mesh.frag", "mesh-vertex-uv-sample", &["VERTEX_COLOR", "TEXCOORDS", "PER_SAMPLE"]),
    ("mesh.frag", "mesh-face-uv-sample", &["FACE_DATA", "TEXCOORDS", "PER_SAMPLE"]),
    // A normal map, lit per pixel only: with and without the base colour texture.
    ("mesh.vert", "mesh-nmap", &["NORMAL_MAP"]),
    ("mesh.vert", "mesh-uv-nmap", &["TEXCOORDS", "NORMAL_MAP"]),
    ("mesh.frag", "mesh-nmap", &["NORMAL_MAP"]),
    ("mesh.frag", "mesh-uv-nmap", &["TEXCOORDS", "NORMAL_MAP"]),
    ("mesh.frag", "mesh-nmap-sample", &["NORMAL_MAP", "PER_SAMPLE"]),
    ("mesh.frag", "mesh-uv-nmap-sample", &["TEXCOORDS", "NORMAL_MAP", "PER_SAMPLE"]),
    // glTF's material maps, lit per pixel, over a texture (the vertex stage is mesh-uv's).
    ("mesh.frag", "mesh-uv-maps", &["TEXCOORDS", "MATERIAL_MAPS"]),
    ("mesh.frag", "mesh-uv-nmap-maps", &["TEXCOORDS", "NORMAL_MAP", "MATERIAL_MAPS"]),
    ("mesh.frag", "mesh-uv-maps-sample", &["TEXCOORDS", "MATERIAL_MAPS", "PER_SAMPLE"]),
    ("mesh.frag", "mesh-uv-nmap-maps-sample", &["TEXCOORDS", "NORMAL_MAP", "MATERIAL_MAPS", "PER_SAMPLE"]),
];

/// A variant shaded per sample: its inputs carry the `sample` qualifier, which GLSL has from
/// 4.00 on, so it is compiled as 4.50 (the source is otherwise the 3.30 one).
fn per_sample(job: &Job) -> bool {
    job.macros.contains(&"PER_SAMPLE")
}

fn main() {
    if let Err(message) = run() {
        eprintln!("{message}");
        std::process::exit(1);
    }
}

/// One compilation: source, output, macros.
struct Job {
    source: PathBuf,
    out: PathBuf,
    macros: Vec<&'static str>,
}

fn run() -> Result<(), String> {
    let dir = PathBuf::from("shaders");
    let out = PathBuf::from(std::env::var("OUT_DIR").map_err(|e| format!("OUT_DIR: {e}"))?);
    println!("cargo:rerun-if-changed=shaders");
    println!("cargo:rerun-if-env-changed=GLSLC");

    let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("shaders/: {e}"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    let mut jobs = Vec::new();
    for path in &entries {
        println!("cargo:rerun-if-changed={}", path.display());
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext == "vert" || ext == "frag" {
            let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("shader");
            jobs.push(Job {
                source: path.clone(),
                out: out.join(format!("{stem}.{ext}.spv")),
                macros: Vec::new(),
            });
        }
    }
    for (source, stem, macros) in VARIANTS {
        let path = dir.join(source);
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        jobs.push(Job {
            out: out.join(format!("{stem}.{ext}.spv")),
            source: path,
            macros: macros.to_vec(),
        });
    }
    // Each mesh stage once more per macro below, named `<stem>-<suffix>`, the variants so far
    // included: the vertex stages for skinned meshes (SKIN) and for morphed ones (MORPH); then
    // every stage for meshes with a colour per vertex (VERTEX_ALBEDO), and with the output
    // passes' fragment outputs (OUTPUT_PASSES: normal, id, multisampled depth), and shadowed by
    // shadow maps (SHADOWS).
    for (stages, suffix, mac) in [
        ("mesh.vert", "skin", "SKIN"),
        ("mesh.vert", "morph", "MORPH"),
        ("mesh", "rgb", "VERTEX_ALBEDO"),
        ("mesh", "passes", "OUTPUT_PASSES"),
        ("mesh", "shadow", "SHADOWS"),
    ] {
        let more: Vec<Job> = (jobs.iter())
            .filter(|j| [j.source.file_name(), j.source.file_stem()].contains(&Some(stages.as_ref())))
            .map(|j| suffixed(&out, j, suffix, mac))
            .collect();
        jobs.extend(more);
    }
    compile_all(&dir, &jobs)?;
    write_table(&out, &jobs)
}

/// `job` once more with `mac` defined, its output `<stem>-<suffix>.<ext>`.
fn suffixed(out: &Path, job: &Job, suffix: &str, mac: &'static str) -> Job {
    let name = job.out.file_name().and_then(|n| n.to_str()).unwrap_or_default();
    let (stem, ext) = name.split_once('.').unwrap_or((name, ""));
    let mut macros = job.macros.clone();
    macros.push(mac);
    Job {
        source: job.source.clone(),
        out: out.join(format!("{stem}-{suffix}.{ext}")),
        macros,
    }
}

/// Writes `spirv.rs`: the table of every compiled file, so the renderer's list of SPIR-V is
/// this build's and cannot drift from it.
fn write_table(out: &Path, jobs: &[Job]) -> Result<(), String> {
    let mut table = String::from(
        "/// (file name, source file, macros, SPIR-V) of every shader and variant build.rs compiled:\n\
         /// the one table of variants, which the renderer looks up by source and macros.\n",
    );
    table.push_str("const SPIRV: &[(&str, &str, &[&str], &[u8])] = &[\n");
    for job in jobs {
        let name = job.out.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let source = job.source.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        table.push_str(&format!(
            "    ({name:?}, {source:?}, &{:?}, include_bytes!({:?})),\n",
            job.macros,
            job.out.display().to_string()
        ));
    }
    table.push_str("];\n");
    let path = out.join("spirv.rs");
    std::fs::write(&path, table).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(not(feature = "shaderc-crate"))]
fn compile_all(dir: &Path, jobs: &[Job]) -> Result<(), String> {
    let glslc = std::env::var_os("GLSLC").map_or_else(|| PathBuf::from("glslc"), PathBuf::from);
    for job in jobs {
        let mut cmd = std::process::Command::new(&glslc);
        cmd.args([
            "--target-env=vulkan1.1",
            "-fauto-map-locations",
            "-fauto-bind-uniforms",
            "-O",
        ])
        .arg("-I")
        .arg(dir);
        for m in &job.macros {
            cmd.arg(format!("-D{m}"));
        }
        // The forced version warns that it overrides the source's; the same source is held to
        // -Werror in its other variants.
        if per_sample(job) {
            cmd.arg("-std=450core");
        } else {
            cmd.arg("-Werror");
        }
        cmd.arg("-o").arg(&job.out).arg(&job.source);
        let output = cmd.output().map_err(|e| {
            format!(
                "cannot run {} ({e}): install Debian's `glslc` package (`make deps` does), set GLSLC to \
                 shaderc's glslc, or build with `--features shaderc-crate` to compile shaderc from source",
                glslc.display()
            )
        })?;
        if !output.status.success() {
            return Err(format!(
                "shader compile failed ({}{}):\n{}",
                job.source.display(),
                if job.macros.is_empty() {
                    String::new()
                } else {
                    format!(", {}", job.macros.join(","))
                },
                String::from_utf8_lossy(&output.stderr)
            ));
        }
    }
    Ok(())
}

#[cfg(feature = "shaderc-crate")]
fn compile_all(dir: &Path, jobs: &[Job]) -> Result<(), String> {
    let compiler = shaderc::Compiler::new().map_err(|e| format!("shaderc: {e}"))?;
    for job in jobs {
        compile_with_crate(&compiler, dir, job)?;
    }
    Ok(())
}

#[cfg(feature = "shaderc-crate")]
fn compile_with_crate(compiler: &shaderc::Compiler, dir: &Path, job: &Job) -> Result<(), String> {
    let path = &job.source;
    let kind = match path.extension().and_then(|e| e.to_str()) {
        Some("vert") => shaderc::ShaderKind::Vertex,
        Some("frag") => shaderc::ShaderKind::Fragment,
        _ => return Err(format!("{}: not a .vert or .frag", path.display())),
    };
    let source = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut options = shaderc::CompileOptions::new().map_err(|e| format!("shaderc: {e}"))?;
    options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_1 as u32);
    options.set_auto_map_locations(true);
    options.set_auto_bind_uniforms(true);
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    for m in &job.macros {
        options.add_macro_definition(m, None);
    }
    if per_sample(job) {
        options.set_forced_version_profile(450, shaderc::GlslProfile::Core);
    } else {
        options.set_warnings_as_errors();
    }
    let include_dir = dir.to_path_buf();
    options.set_include_callback(move |name, _kind, _from, _depth| {
        let p = include_dir.join(name);
        std::fs::read_to_string(&p)
            .map(|content| shaderc::ResolvedInclude {
                resolved_name: p.display().to_string(),
                content,
            })
            .map_err(|e| format!("{}: {e}", p.display()))
    });
    let name = path.display().to_string();
    let spv = compiler
        .compile_into_spirv(&source, kind, &name, "main", Some(&options))
        .map_err(|e| format!("shader compile failed ({}):\n{e}", job.macros.join(",")))?;
    std::fs::write(&job.out, spv.as_binary_u8()).map_err(|e| format!("{}: {e}", job.out.display()))
}
