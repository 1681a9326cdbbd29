//! Compiles the GLSL in `shaders/` to SPIR-V in `OUT_DIR` with shaderc.
//!
//! Every `*.vert` and `*.frag` is compiled once as it is; the mesh shaders are compiled once
//! more per interface variant (see `shaders/common.glsl`). `#include` resolves inside
//! `shaders/`. A compile error fails the build with shaderc's own message, which names the
//! file and line.

use std::path::{Path, PathBuf};

/// Extra variants: (source, output stem, macros).
const VARIANTS: &[(&str, &str, &[&str])] = &[
    ("mesh.vert", "mesh-face", &["FACE_DATA"]),
    ("mesh.vert", "mesh-uv", &["TEXCOORDS"]),
    ("mesh.vert", "mesh-face-uv", &["FACE_DATA", "TEXCOORDS"]),
    ("mesh.frag", "mesh-uv", &["TEXCOORDS"]),
    ("mesh.frag", "mesh-face", &["FACE_DATA"]),
    ("mesh.frag", "mesh-face-uv", &["FACE_DATA", "TEXCOORDS"]),
];

fn main() {
    if let Err(message) = run() {
        eprintln!("{message}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let dir = PathBuf::from("shaders");
    let out = PathBuf::from(std::env::var("OUT_DIR").map_err(|e| format!("OUT_DIR: {e}"))?);
    println!("cargo:rerun-if-changed=shaders");

    let compiler = shaderc::Compiler::new().map_err(|e| format!("shaderc: {e}"))?;
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("shaders/: {e}"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for path in &entries {
        println!("cargo:rerun-if-changed={}", path.display());
    }
    for path in &entries {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext != "vert" && ext != "frag" {
            continue;
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("shader");
        compile(&compiler, &dir, path, &out.join(format!("{stem}.{ext}.spv")), &[])?;
    }
    for (source, stem, macros) in VARIANTS {
        let path = dir.join(source);
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        compile(&compiler, &dir, &path, &out.join(format!("{stem}.{ext}.spv")), macros)?;
    }
    Ok(())
}

fn compile(compiler: &shaderc::Compiler, dir: &Path, path: &Path, out: &Path, macros: &[&str]) -> Result<(), String> {
    let kind = match path.extension().and_then(|e| e.to_str()) {
        Some("vert") => shaderc::ShaderKind::Vertex,
        Some("frag") => shaderc::ShaderKind::Fragment,
        _ => return Err(format!("{}: not a .vert or .frag", path.display())),
    };
    let source = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut options = shaderc::CompileOptions::new().map_err(|e| format!("shaderc: {e}"))?;
    options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_1 as u32);
    // GLSL 330 has no `layout(location)` on varyings: number them in declaration order, which
    // common.glsl makes the same in both stages.
    options.set_auto_map_locations(true);
    options.set_auto_bind_uniforms(true);
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    options.set_warnings_as_errors();
    for m in macros {
        options.add_macro_definition(m, None);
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
        .map_err(|e| format!("shader compile failed ({}):\n{e}", macros.join(",")))?;
    std::fs::write(out, spv.as_binary_u8()).map_err(|e| format!("{}: {e}", out.display()))
}
