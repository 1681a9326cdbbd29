//! `ashade-lab glb` and `ashade-lab load`: a scene's first object written as a GLB (for the
//! glTF pictures and the load benchmark), and one load of a file timed in a process of its
//! own, with its peak resident memory.

use std::path::Path;

use anyhow::Context as _;
use ashade::Scene;
use serde_json::json;

/// Writes `scene`'s first object to `out` as a GLB: positions, normals, texture coordinates
/// and indices in the binary chunk, its colour as `baseColorFactor` (no metal, full
/// roughness), its texture (if any) as an embedded PNG, and the scene's camera as a glTF
/// camera node; then `merge`'s top-level keys replace the document's.
pub fn write_glb(scene: &Scene, out: &Path, merge: Option<serde_json::Value>) -> anyhow::Result<()> {
    let o = scene.objects.first().context("the scene has no object")?;
    let m = &o.mesh;
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut view = |bin: &mut Vec<u8>, bytes: &[u8]| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(bytes);
        views.len() - 1
    };
    let floats = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|c| c.to_le_bytes()).collect() };
    let (lo, hi) = m.positions.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
        (
            std::array::from_fn(|k| lo[k].min(p[k])),
            std::array::from_fn(|k| hi[k].max(p[k])),
        )
    });
    let n = m.positions.len();
    let pos = view(&mut bin, &floats(m.positions.as_flattened()));
    let nrm = view(&mut bin, &floats(m.normals.as_flattened()));
    let ix = view(
        &mut bin,
        &m.indices.iter().flat_map(|i| i.to_le_bytes()).collect::<Vec<_>>(),
    );
    let mut accessors = vec![
        json!({"bufferView": pos, "componentType": 5126, "type": "VEC3", "count": n, "min": lo, "max": hi}),
        json!({"bufferView": nrm, "componentType": 5126, "type": "VEC3", "count": n}),
        json!({"bufferView": ix, "componentType": 5125, "type": "SCALAR", "count": m.indices.len()}),
    ];
    let mut attributes = json!({"POSITION": 0, "NORMAL": 1});
    if let Some(uv) = &m.texcoords {
        let v = view(&mut bin, &floats(uv.as_flattened()));
        accessors.push(json!({"bufferView": v, "componentType": 5126, "type": "VEC2", "count": n}));
        attributes["TEXCOORD_0"] = json!(accessors.len() - 1);
    }
    let c = o.material.color;
    let mut pbr = json!({"baseColorFactor": [c[0], c[1], c[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0});
    let mut extra = json!({});
    if let (Some(t), Some(_)) = (&o.material.texture, &m.texcoords) {
        let mut png = Vec::new();
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&t.rgba, t.width, t.height, image::ExtendedColorType::Rgba8)
            .context("encoding the texture")?;
        let v = view(&mut bin, &png);
        extra = json!({"images": [{"bufferView": v, "mimeType": "image/png"}], "textures": [{"source": 0}]});
        pbr["baseColorFactor"] = json!([1.0, 1.0, 1.0, 1.0]);
        pbr["baseColorTexture"] = json!({"index": 0});
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "ashade-lab glb"},
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
        "materials": [{"pbrMetallicRoughness": pbr}],
        "meshes": [{"name": m.name, "primitives": [{"attributes": attributes, "indices": 2, "material": 0}]}],
        "cameras": [camera_json(&scene.camera)],
        "nodes": [{"mesh": 0}, camera_node(&scene.camera)],
        "scenes": [{"nodes": [0, 1]}],
        "scene": 0,
    });
    for more in [Some(extra), merge].into_iter().flatten() {
        if let (Some(d), serde_json::Value::Object(e)) = (doc.as_object_mut(), more) {
            d.extend(e);
        }
    }
    let mut json = serde_json::to_vec(&doc)?;
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut glb = Vec::with_capacity(total);
    for word in [0x4654_6C67u32, 2, total as u32, json.len() as u32, 0x4E4F_534A] {
        glb.extend_from_slice(&word.to_le_bytes());
    }
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    std::fs::write(out, glb).with_context(|| format!("writing {}", out.display()))
}

/// The glTF perspective camera of `c` (its far plane as `zfar` where finite).
fn camera_json(c: &ashade::scene::Camera) -> serde_json::Value {
    let mut p = json!({"yfov": c.fov_y_deg.to_radians(), "znear": c.near});
    if c.far.is_finite() {
        p["zfar"] = json!(c.far);
    }
    json!({"type": "perspective", "perspective": p})
}

/// The node that places `c`: at its eye, its −Z toward the target, its +Y up.
fn camera_node(c: &ashade::scene::Camera) -> serde_json::Value {
    let (right, up, back) = c.basis();
    let q = glam::DQuat::from_mat3(&glam::DMat3::from_cols(right, up, back));
    json!({"camera": 0, "translation": c.eye.to_array(), "rotation": [q.x, q.y, q.z, q.w]})
}

/// Writes `scene`'s first object to `out` as an OBJ: `v`, `vn`, `vt` (v flipped back to OBJ's
/// bottom-left origin) and `f v/vt/vn`.
pub fn write_obj(scene: &Scene, out: &Path) -> anyhow::Result<()> {
    use std::fmt::Write as _;
    let o = scene.objects.first().context("the scene has no object")?;
    let m = &o.mesh;
    let mut s = String::with_capacity(m.positions.len() * 80 + m.indices.len() * 12);
    for p in &m.positions {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    for n in &m.normals {
        let _ = writeln!(s, "vn {} {} {}", n[0], n[1], n[2]);
    }
    let uv = m.texcoords.is_some();
    for t in m.texcoords.iter().flatten() {
        let _ = writeln!(s, "vt {} {}", t[0], 1.0 - t[1]);
    }
    for t in m.indices.chunks_exact(3) {
        let c = |i: u32| {
            if uv {
                format!("{0}/{0}/{0}", i + 1)
            } else {
                format!("{0}//{0}", i + 1)
            }
        };
        let _ = writeln!(s, "f {} {} {}", c(t[0]), c(t[1]), c(t[2]));
    }
    std::fs::write(out, s).with_context(|| format!("writing {}", out.display()))
}

/// This process's peak resident memory, MiB (`VmHWM`).
pub fn peak_mib() -> anyhow::Result<f64> {
    let status = std::fs::read_to_string("/proc/self/status").context("reading /proc/self/status")?;
    let kib: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .context("no VmHWM in /proc/self/status")?;
    Ok(kib / 1024.0)
}

use image::ImageEncoder as _;
