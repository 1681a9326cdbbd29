//! glTF 2.0 files, made here: the same mesh as OBJ and as glTF renders byte-identically; a
//! node hierarchy composes its transforms; quantised and sparse accessors decode; a GLB
//! renders through the binary; every malformed file gives one located error.

#[path = "../../tests/common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};

use ashade::shading::Preset;
use ashade::Scene;
use common::{assert_clean, differing_pixels, renderer};
use glam::{DMat4, DQuat, DVec3};
use serde_json::{json, Value};

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A glTF under construction: one buffer, its views and accessors appended as data goes in.
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn new() -> Builder {
        Builder {
            bin: Vec::new(),
            views: Vec::new(),
            accessors: Vec::new(),
        }
    }

    /// Appends `bytes` as a view; returns its index.
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// An accessor over a new view of `bytes`.
    fn accessor(&mut self, bytes: &[u8], component: u32, kind: &str, count: usize, extra: Value) -> usize {
        let view = self.view(bytes);
        let mut a = json!({"bufferView": view, "componentType": component, "type": kind, "count": count});
        if let (Some(a), Value::Object(e)) = (a.as_object_mut(), extra) {
            a.extend(e);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn floats(&mut self, v: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        let (lo, hi) = v.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
            (
                std::array::from_fn(|k| lo[k].min(p[k])),
                std::array::from_fn(|k| hi[k].max(p[k])),
            )
        });
        self.accessor(&bytes, 5126, "VEC3", v.len(), json!({"min": lo, "max": hi}))
    }

    /// Texture coordinates, as a VEC2 float accessor.
    fn uvs(&mut self, v: &[[f32; 2]]) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        self.accessor(&bytes, 5126, "VEC2", v.len(), json!({}))
    }

    fn indices(&mut self, ix: &[u32]) -> usize {
        let bytes: Vec<u8> = ix.iter().flat_map(|i| i.to_le_bytes()).collect();
        self.accessor(&bytes, 5125, "SCALAR", ix.len(), json!({}))
    }

    /// The whole document, with `rest` (meshes, nodes, scenes…) merged in, its buffer a data URI.
    fn document(&self, rest: Value) -> Value {
        use base64::Engine as _;
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&self.bin)
        );
        let mut doc = json!({
            "asset": {"version": "2.0"},
            "buffers": [{"byteLength": self.bin.len(), "uri": uri}],
            "bufferViews": self.views,
            "accessors": self.accessors,
        });
        if let (Some(d), Value::Object(r)) = (doc.as_object_mut(), rest) {
            d.extend(r);
        }
        doc
    }

    /// The document as a GLB: the buffer as the binary chunk.
    fn glb(&self, rest: Value) -> Vec<u8> {
        let mut doc = self.document(rest);
        doc["buffers"] = json!([{"byteLength": self.bin.len()}]);
        let mut json = serde_json::to_vec(&doc).unwrap();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::new();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}

/// The mesh's primitive, materialised as `color` with no metal and full roughness.
fn mesh_json(b: &mut Builder, m: &ashade::mesh::Mesh, color: [f32; 3]) -> Value {
    let (pos, nrm, ix) = (b.floats(&m.positions), b.floats(&m.normals), b.indices(&m.indices));
    json!({
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm}, "indices": ix, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {
            "baseColorFactor": [color[0], color[1], color[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}],
    })
}

/// [`mesh_json`] with the mesh's texture coordinates as `TEXCOORD_0`.
fn textured_mesh_json(b: &mut Builder, m: &ashade::mesh::Mesh, color: [f32; 3]) -> Value {
    let mut rest = mesh_json(b, m, color);
    let uv = b.uvs(m.texcoords.as_ref().unwrap());
    rest["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv);
    rest
}

/// `a` with `b`'s keys added.
fn merged(mut a: Value, b: Value) -> Value {
    if let (Some(a), Value::Object(b)) = (a.as_object_mut(), b) {
        a.extend(b);
    }
    a
}

fn write(dir: &Path, name: &str, doc: &Value) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_vec_pretty(doc).unwrap()).unwrap();
    p
}

/// `image` encoded as `format` (PNG or WebP), for a glTF image's bytes.
fn encoded(image: image::RgbaImage, format: image::ImageFormat) -> Vec<u8> {
    let mut bytes = Vec::new();
    image.write_to(&mut std::io::Cursor::new(&mut bytes), format).unwrap();
    bytes
}

/// The mesh as OBJ text, one `v`/`vn` per vertex and faces in the same order.
fn obj_text(m: &ashade::mesh::Mesh) -> String {
    let mut s = String::new();
    for p in &m.positions {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for n in &m.normals {
        s += &format!("vn {} {} {}\n", n[0], n[1], n[2]);
    }
    for t in m.indices.chunks_exact(3) {
        s += &format!("f {0}//{0} {1}//{1} {2}//{2}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

#[test]
fn the_same_mesh_as_obj_and_as_gltf_renders_byte_identically() {
    let dir = out_dir("gltf-vs-obj");
    let mesh = ashade::mesh::torus(12).unwrap();
    // Positions and normals that print and parse back exactly, so both files hold one mesh.
    let round =
        |v: &[[f32; 3]]| -> Vec<[f32; 3]> { v.iter().map(|p| p.map(|c| format!("{c}").parse().unwrap())).collect() };
    let mesh = ashade::mesh::Mesh {
        positions: round(&mesh.positions),
        normals: round(&mesh.normals),
        texcoords: None,
        colors: None,
        ..mesh
    };
    std::fs::write(dir.join("torus.obj"), obj_text(&mesh)).unwrap();
    let mut b = Builder::new();
    let rest = mesh_json(&mut b, &mesh, ashade::scene::Material::default().color);
    let doc = b.document(merged(
        json!({"nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0}),
        rest,
    ));
    let gltf = write(&dir, "torus.gltf", &doc);
    let mut r = renderer();
    for preset in [Preset::Flat, Preset::Gouraud, Preset::Gooch] {
        let mut a = Scene::from_obj(&dir.join("torus.obj")).unwrap();
        let mut g = Scene::from_gltf(&gltf).unwrap();
        assert_eq!(g.objects.len(), 1);
        assert_eq!(
            g.objects[0].mesh.indices.len(),
            a.objects[0].mesh.indices.len(),
            "the same triangles"
        );
        assert_eq!(a.camera, g.camera, "framed alike");
        for s in [&mut a, &mut g] {
            s.size = (160, 120);
            s.set_preset(preset);
            // The glTF's highlight colour is its F0 (0.04); the OBJ's the lecture's 1.
            s.objects[0].material.specular = [1.0; 3];
            s.objects[0].material.shininess = 32.0;
        }
        let (fa, fg) = (r.render(&a).unwrap(), r.render(&g).unwrap());
        assert!(common::lit_pixels(&fa) > 500, "{preset}: in view");
        assert_eq!(differing_pixels(&fa, &fg), 0, "{preset}: OBJ and glTF differ");
    }
    assert_clean(r);
}

#[test]
fn a_three_level_hierarchy_with_a_rotation_and_a_mirror_composes_its_transforms() {
    let dir = out_dir("gltf-nodes");
    let mut b = Builder::new();
    let rest = mesh_json(&mut b, &ashade::mesh::cube(), [0.5, 0.5, 0.5]);
    let q = DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2);
    let mirror = DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0));
    let mut doc = b.document(rest);
    doc["nodes"] = json!([
        {"translation": [1.0, 0.0, 0.0], "children": [1]},
        {"rotation": [q.x, q.y, q.z, q.w], "scale": [2.0, 2.0, 2.0], "children": [2]},
        {"matrix": mirror.to_cols_array(), "translation": null, "mesh": 0},
    ]);
    doc["nodes"][2].as_object_mut().unwrap().remove("translation");
    doc["scenes"] = json!([{"nodes": [0]}]);
    let s = Scene::from_gltf(&write(&dir, "nodes.gltf", &doc)).unwrap();
    assert_eq!(s.objects.len(), 1);
    let expected = DMat4::from_translation(DVec3::X)
        * DMat4::from_scale_rotation_translation(DVec3::splat(2.0), q, DVec3::ZERO)
        * mirror;
    let got = s.objects[0].transform;
    assert!(got.abs_diff_eq(expected, 1e-6), "{got:?}\n!= {expected:?}");
    // A corner goes where the product sends it: (1,1,1), mirrored (−1,1,1), doubled (−2,2,2),
    // turned 90° about Y (x, z) → (z, −x): (2,2,2), moved by +X: (3,2,2).
    let c = got.transform_point3(DVec3::ONE);
    assert!(c.abs_diff_eq(DVec3::new(3.0, 2.0, 2.0), 1e-6), "{c}");
    let mut r = renderer();
    let mut s = s;
    s.size = (96, 96);
    let f = r.render(&s).unwrap();
    assert!(
        common::lit_pixels(&f) > 500,
        "the mirrored cube is drawn (culled on the right side)"
    );
    drop(f);
    assert_clean(r);
}

#[test]
fn quantised_and_sparse_accessors_decode_to_the_positions_they_encode() {
    let dir = out_dir("gltf-accessors");
    let mut b = Builder::new();
    // A triangle as normalised i16 (KHR_mesh_quantization), its third vertex replaced by a
    // sparse substitution.
    let q: Vec<u8> = [[0i16, 0, 0, 0], [32767, 0, 0, 0], [0, 0, 0, 0]]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let view = b.view(&q);
    let sparse_ix = b.view(&2u16.to_le_bytes());
    let sparse_val: Vec<u8> = [0i16, 32767, 0].iter().flat_map(|c| c.to_le_bytes()).collect();
    let sparse_v = b.view(&sparse_val);
    b.views[view]["byteStride"] = json!(8);
    b.accessors.push(json!({
        "bufferView": view, "componentType": 5122, "normalized": true, "type": "VEC3", "count": 3,
        "min": [0, 0, 0], "max": [1, 1, 0],
        "sparse": {"count": 1, "indices": {"bufferView": sparse_ix, "componentType": 5123},
                   "values": {"bufferView": sparse_v}}
    }));
    let mut doc = b.document(json!({
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
        "extensionsUsed": ["KHR_mesh_quantization"], "extensionsRequired": ["KHR_mesh_quantization"],
    }));
    let s = Scene::from_gltf(&write(&dir, "quantised.gltf", &doc)).unwrap();
    assert_eq!(
        s.objects[0].mesh.positions,
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    );
    // No normals given: the face normal, +Z for this counter-clockwise triangle.
    assert!(s.objects[0].mesh.normals.iter().all(|n| *n == [0.0, 0.0, 1.0]));
    // A required extension that is not read is refused by name.
    doc["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    let e = Scene::from_gltf(&write(&dir, "draco.gltf", &doc))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("KHR_draco_mesh_compression") && e.contains("extensionsRequired"),
        "{e}"
    );
}

/// Writes `doc` after `edit`, and returns the load's error text.
fn refused(dir: &Path, name: &str, doc: &Value, edit: impl FnOnce(&mut Value)) -> String {
    let mut d = doc.clone();
    edit(&mut d);
    let p = write(dir, name, &d);
    match Scene::from_gltf(&p) {
        Ok(_) => panic!("{name}: loaded"),
        Err(e) => {
            let text = e.to_string();
            assert!(text.contains(name), "{name}: the message names the file: {text}");
            assert!(!text.contains('\n'), "{name}: one line: {text}");
            text
        }
    }
}

#[test]
fn every_malformed_file_gives_one_located_error() {
    let dir = out_dir("gltf-bad");
    let mut b = Builder::new();
    let rest = mesh_json(&mut b, &ashade::mesh::cube(), [0.5; 3]);
    let mut doc = b.document(rest);
    doc["nodes"] = json!([{"mesh": 0}]);
    doc["scenes"] = json!([{"nodes": [0]}]);
    Scene::from_gltf(&write(&dir, "good.gltf", &doc)).expect("the unbroken file loads");
    let e = refused(&dir, "count.gltf", &doc, |d| {
        d["accessors"][0]["count"] = json!(1_000_000)
    });
    assert!(e.contains("accessors[0]") || e.contains("POSITION"), "{e}");
    let e = refused(&dir, "offset.gltf", &doc, |d| {
        d["bufferViews"][0]["byteOffset"] = json!(1 << 30)
    });
    assert!(e.contains("bufferViews[0]"), "{e}");
    let e = refused(&dir, "stride.gltf", &doc, |d| {
        d["bufferViews"][0]["byteStride"] = json!(4)
    });
    assert!(e.contains("POSITION") || e.contains("bufferViews"), "{e}");
    let e = refused(&dir, "index.gltf", &doc, |d| {
        d["meshes"][0]["primitives"][0]["indices"] = json!(1)
    });
    assert!(e.contains("indices"), "{e}");
    let e = refused(&dir, "missing.gltf", &doc, |d| {
        d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(9)
    });
    assert!(e.contains("meshes[0].primitives[0].attributes"), "{e}");
    let e = refused(&dir, "cycle.gltf", &doc, |d| {
        d["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}])
    });
    assert!(e.contains("nodes["), "{e}");
    let e = refused(&dir, "huge-index.gltf", &doc, |d| {
        d["accessors"][2]["count"] = json!(u32::MAX)
    });
    assert!(e.contains("accessors[2]") || e.contains("indices"), "{e}");
    let e = refused(&dir, "nan.gltf", &doc, |d| {
        d["nodes"][0]["translation"] = json!([1e308, 1e308, 1e308])
    });
    assert!(
        e.contains("nodes[0]") || e.contains("transform") || e.contains("finite"),
        "{e}"
    );
    std::fs::write(dir.join("json.gltf"), b"{\"asset\": {\"version\": \"2.0\"},").unwrap();
    let e = Scene::from_gltf(&dir.join("json.gltf")).err().unwrap().to_string();
    assert!(e.contains("json.gltf") && e.contains("glTF"), "{e}");
}

#[test]
fn a_glb_renders_through_the_binary_and_points_are_skipped_with_a_warning() {
    let dir = out_dir("gltf-glb");
    let mut b = Builder::new();
    let mut rest = mesh_json(&mut b, &ashade::mesh::uv_sphere(12).unwrap(), [0.2, 0.6, 0.3]);
    let pos = rest["meshes"][0]["primitives"][0]["attributes"]["POSITION"].clone();
    rest["meshes"][0]["primitives"]
        .as_array_mut()
        .unwrap()
        .push(json!({"attributes": {"POSITION": pos}, "mode": 0}));
    let glb = b.glb(merged(
        json!({"nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}),
        rest,
    ));
    let path = dir.join("sphere.glb");
    std::fs::write(&path, glb).unwrap();
    let s = Scene::open(&path, false).unwrap();
    assert_eq!(s.objects.len(), 1, "the points primitive is not an object");
    assert!(
        s.warnings.iter().any(|w| w.contains("primitives[1]")),
        "{:?}",
        s.warnings
    );
    let png = dir.join("sphere.png");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashade"))
        .args(["render", "--mode", "phong", "-o"])
        .arg(&png)
        .arg(&path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("primitives[1]"), "the warning is shown: {stderr}");
    let img = image::open(&png).unwrap().to_rgb8();
    assert!(
        img.pixels().filter(|p| p.0 != [0, 0, 0]).count() > 10_000,
        "the sphere is drawn"
    );
}

#[test]
fn a_gltf_camera_views_the_scene_as_the_camera_it_describes() {
    let dir = out_dir("gltf-camera");
    let mut b = Builder::new();
    let rest = mesh_json(&mut b, &ashade::mesh::cube(), [0.7, 0.4, 0.2]);
    let mut doc = b.document(rest);
    // Turned 30° about Y and moved back along its own +Z: it looks down its −Z at the origin.
    let q = DQuat::from_rotation_y(30f64.to_radians());
    let eye = q * DVec3::new(0.0, 0.0, 4.0);
    doc["nodes"] = json!([
        {"mesh": 0},
        {"camera": 0, "rotation": [q.x, q.y, q.z, q.w], "translation": eye.to_array()},
        {"camera": 1, "translation": [0.0, 6.0, 0.0], "rotation": [-0.5f64.sqrt(), 0.0, 0.0, 0.5f64.sqrt()]},
    ]);
    doc["cameras"] = json!([
        {"type": "perspective", "name": "front", "perspective": {"yfov": 0.7, "znear": 0.1, "zfar": 50.0, "aspectRatio": 1.0}},
        {"type": "perspective", "name": "top", "perspective": {"yfov": 0.9, "znear": 0.5}},
    ]);
    doc["scenes"] = json!([{"nodes": [0, 1, 2]}]);
    let s = Scene::from_gltf(&write(&dir, "camera.gltf", &doc)).unwrap();
    assert_eq!(
        s.cameras.iter().map(|c| c.0.as_str()).collect::<Vec<_>>(),
        ["front", "top"]
    );
    let described = ashade::scene::Camera {
        eye,
        target: DVec3::ZERO,
        up: DVec3::Y,
        fov_y_deg: 0.7f64.to_degrees(),
        ortho: None,
        intrinsics: None,
        near: 0.1,
        far: 50.0,
    };
    // glTF stores f32: the same camera to f32's precision.
    let (a, b) = (s.camera.view_projection(1.5), described.view_projection(1.5));
    assert!(a.abs_diff_eq(b, 1e-6), "{a:?}\n!= {b:?}");
    assert!((s.camera.eye - eye).length() < 1e-6);
    let mut toml_like = s.clone();
    toml_like.camera = described;
    let (mut s, mut t) = (s, toml_like);
    for x in [&mut s, &mut t] {
        x.size = (120, 80);
    }
    let mut r = renderer();
    let (fs, ft) = (r.render(&s).unwrap(), r.render(&t).unwrap());
    assert!(common::lit_pixels(&fs) > 500, "the cube is in view");
    assert_eq!(
        differing_pixels(&fs, &ft),
        0,
        "the glTF camera and the one it describes differ"
    );
    // The second by name, with no zfar: an infinite far plane, looking down −Y.
    s.use_camera("top").unwrap();
    assert!(s.camera.far.is_infinite());
    assert!((s.camera.target - s.camera.eye)
        .normalize()
        .abs_diff_eq(-DVec3::Y, 1e-6));
    assert!(!r.render(&s).unwrap().rgba.is_empty());
    let e = s.use_camera("5").err().unwrap().to_string();
    assert!(e.contains("0: front") && e.contains("1: top"), "{e}");
    assert_clean(r);
}

#[test]
fn a_scene_file_places_a_gltf_as_an_object_and_a_bad_one_names_its_line() {
    let dir = out_dir("gltf-toml");
    let mut b = Builder::new();
    let rest = mesh_json(&mut b, &ashade::mesh::cube(), [0.3, 0.5, 0.7]);
    let mut doc = b.document(rest);
    doc["nodes"] = json!([{"mesh": 0, "translation": [0.0, 1.0, 0.0]}]);
    doc["scenes"] = json!([{"nodes": [0]}]);
    write(&dir, "cube.gltf", &doc);
    let toml = "[camera]\neye = [0, 2, 6]\ntarget = [0, 0, 0]\n\n[[object]]\nmesh = \"cube.gltf\"\ntranslate = [2, 0, 0]\nmode = \"phong\"\n";
    std::fs::write(dir.join("scene.toml"), toml).unwrap();
    let s = Scene::load(&dir.join("scene.toml")).unwrap();
    assert_eq!(s.objects.len(), 1);
    let o = &s.objects[0];
    assert!(o
        .transform
        .abs_diff_eq(DMat4::from_translation(DVec3::new(2.0, 1.0, 0.0)), 1e-12));
    assert_eq!(
        o.shading,
        Preset::Phong.shading(),
        "the object's mode over the material's choice"
    );
    assert_eq!(o.material.color, [0.3, 0.5, 0.7], "the glTF's material");
    let mut r = renderer();
    let mut s = s;
    s.size = (96, 64);
    assert!(common::lit_pixels(&r.render(&s).unwrap()) > 300);
    assert_clean(r);
    std::fs::write(dir.join("bad.toml"), toml.replace("cube.gltf", "missing.glb")).unwrap();
    let e = Scene::load(&dir.join("bad.toml")).err().unwrap().to_string();
    assert!(e.contains("line 6") && e.contains("missing.glb"), "{e}");
}

#[test]
fn an_animated_cube_at_half_a_second_is_the_interpolated_transform() {
    let dir = out_dir("gltf-animation");
    let mut b = Builder::new();
    let rest = mesh_json(&mut b, &ashade::mesh::cube(), [0.6, 0.6, 0.2]);
    let scalars = |b: &mut Builder, v: &[f32]| {
        let bytes: Vec<u8> = v.iter().flat_map(|c| c.to_le_bytes()).collect();
        b.accessor(
            &bytes,
            5126,
            "SCALAR",
            v.len(),
            json!({"min": [v[0]], "max": [v[v.len() - 1]]}),
        )
    };
    let vec = |b: &mut Builder, v: &[f32], kind: &str, n: usize| {
        let bytes: Vec<u8> = v.iter().flat_map(|c| c.to_le_bytes()).collect();
        b.accessor(&bytes, 5126, kind, n, json!({}))
    };
    let times = scalars(&mut b, &[0.0, 1.0]);
    let moves = vec(&mut b, &[0.0, 0.0, 0.0, 2.0, 0.0, 0.0], "VEC3", 2);
    let q = DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2);
    let turns = vec(
        &mut b,
        &[0.0, 0.0, 0.0, 1.0, q.x as f32, q.y as f32, q.z as f32, q.w as f32],
        "VEC4",
        2,
    );
    let step_times = scalars(&mut b, &[0.0, 0.4, 2.0]);
    let steps = vec(&mut b, &[1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0], "VEC3", 3);
    // CUBICSPLINE: (in-tangent, value, out-tangent) per key; zero tangents ease in and out.
    let cubic = vec(
        &mut b,
        &[
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ],
        "VEC3",
        6,
    );
    let mut doc = b.document(rest);
    doc["nodes"] = json!([{"mesh": 0, "children": [1]}, {"mesh": 0, "translation": [0.0, 0.0, -3.0]}]);
    doc["scenes"] = json!([{"nodes": [0]}]);
    doc["animations"] = json!([
        {"name": "slide", "samplers": [
            {"input": times, "output": moves, "interpolation": "LINEAR"},
            {"input": times, "output": turns, "interpolation": "LINEAR"}],
         "channels": [
            {"sampler": 0, "target": {"node": 0, "path": "translation"}},
            {"sampler": 1, "target": {"node": 0, "path": "rotation"}}]},
        {"name": "other", "samplers": [
            {"input": step_times, "output": steps, "interpolation": "STEP"},
            {"input": times, "output": cubic, "interpolation": "CUBICSPLINE"}],
         "channels": [
            {"sampler": 0, "target": {"node": 0, "path": "scale"}},
            {"sampler": 1, "target": {"node": 1, "path": "translation"}}]},
    ]);
    let mut s = Scene::from_gltf(&write(&dir, "animated.gltf", &doc)).unwrap();
    assert!(s.is_animated());
    assert_eq!(s.animations.len(), 2);
    // Frame 15 at 30 fps: half way, so half the slide and half the turn (slerp).
    let half = s.at_frame(15);
    let expected = DMat4::from_rotation_translation(DQuat::IDENTITY.slerp(q, 0.5), DVec3::new(1.0, 0.0, 0.0));
    assert!(
        half.objects[0].transform.abs_diff_eq(expected, 1e-6),
        "{:?}",
        half.objects[0].transform
    );
    assert!(half.objects[1]
        .transform
        .abs_diff_eq(expected * DMat4::from_translation(-3.0 * DVec3::Z), 1e-6));
    // The same frame as a still scene with that transform: the same bytes.
    let mut still = s.clone();
    still.animation = None;
    still.objects[0].transform = expected;
    still.objects[1].transform = expected * DMat4::from_translation(-3.0 * DVec3::Z);
    let mut frame = half.clone();
    for x in [&mut frame, &mut still] {
        x.size = (96, 72);
    }
    let mut r = renderer();
    let (fa, fb) = (r.render(&frame).unwrap(), r.render(&still).unwrap());
    assert!(common::lit_pixels(&fa) > 200);
    assert_eq!(differing_pixels(&fa, &fb), 0, "the animated frame and the still differ");
    assert_clean(r);
    // STEP holds each key; CUBICSPLINE with zero tangents is smoothstep between its keys.
    s.use_animation("other").unwrap();
    s.fps = 10.0;
    let scale_at = |s: &Scene, k: u32| s.at_frame(k).objects[0].transform.x_axis.x;
    // (The key at 0.4 s is 0.4 in f32, a little after frame 4's 0.4 s in f64.)
    assert_eq!(
        (scale_at(&s, 0), scale_at(&s, 3), scale_at(&s, 5), scale_at(&s, 30)),
        (1.0, 1.0, 2.0, 3.0)
    );
    // The child's translation, under its parent's stepped scale.
    let x_at = |k: u32| s.at_frame(k).objects[1].transform.w_axis.x;
    let smooth = |u: f64| 4.0 * (3.0 * u * u - 2.0 * u * u * u);
    for k in [0, 2, 5, 8, 10] {
        let expected = scale_at(&s, k) * smooth(k as f64 / 10.0);
        assert!(
            (x_at(k) - expected).abs() < 1e-5,
            "frame {k}: {} against {expected}",
            x_at(k)
        );
    }
    assert!(s.use_animation("9").err().unwrap().to_string().contains("0: slide"));
}

/// The conformance GLB's orthographic camera and spot and distant lights, written out as the
/// TOML keys that describe them, load to the same camera and lights and render the same image.
#[test]
fn an_orthographic_camera_and_a_spot_light_read_the_same_from_toml_as_from_gltf() {
    let dir = out_dir("gltf-ortho-spot");
    let glb = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("assets/conform/sphere.glb");
    let mut g = Scene::from_gltf(&glb).unwrap();
    g.use_camera("orthographic").unwrap();
    let c = g.camera;
    assert_eq!((c.ortho, c.near, c.far), (Some(1.3f32 as f64), 0.1f32 as f64, 100.0));
    let [ashade::scene::Light::Spot {
        position,
        direction,
        inner_deg,
        outer_deg,
        color,
        falloff,
    }, ashade::scene::Light::Directional {
        direction: d2,
        color: c2,
    }] = g.lights[..]
    else {
        panic!("a spot and a distant light: {:?}", g.lights);
    };
    assert_eq!(falloff, ashade::scene::Falloff::InverseSquare { range: Some(4.0) });
    // c_l = colour × intensity (9 cd), as docs/gltf.md maps it.
    assert_eq!(color, [9.0, 0.95f32 * 9.0, 0.9f32 * 9.0]);
    let m = &g.objects[0].material;
    let v = |a: DVec3| format!("[{:?}, {:?}, {:?}]", a.x, a.y, a.z);
    let f = |a: [f32; 3]| format!("[{:?}, {:?}, {:?}]", a[0], a[1], a[2]);
    let toml = format!(
        "mode = \"blinn-phong\"\nambient = {amb}\n\
         [camera]\neye = {eye}\ntarget = {target}\nup = {up}\northo = {h:?}\nnear = {near:?}\nfar = {far:?}\n\
         [[light]]\ntype = \"spot\"\nposition = {pos}\ndirection = {dir}\ninner_cone = {inner_deg:?}\n\
         outer_cone = {outer_deg:?}\ncolor = {col}\nfalloff = \"inverse-square\"\nrange = 4.0\n\
         [[light]]\ntype = \"directional\"\ndirection = {d2}\ncolor = {c2}\n\
         [[object]]\nmesh = \"sphere\"\nstacks = 24\n\
         [object.material]\ncolor = {mc}\nspecular = {ms}\nshininess = {p:?}\n",
        amb = f(g.ambient),
        eye = v(c.eye),
        target = v(c.target),
        up = v(c.up),
        h = c.ortho.unwrap(),
        near = c.near,
        far = c.far,
        pos = v(position),
        dir = v(direction),
        col = f(color),
        d2 = v(d2),
        c2 = f(c2),
        mc = f(m.color),
        ms = f(m.specular),
        p = m.shininess,
    );
    let path = dir.join("ortho-spot.toml");
    std::fs::write(&path, toml).unwrap();
    let mut t = Scene::load(&path).unwrap();
    assert_eq!(t.camera.ortho, c.ortho);
    for s in [&mut g, &mut t] {
        s.size = (96, 96);
    }
    let mut r = renderer();
    let (fg, ft) = (r.render(&g).unwrap(), r.render(&t).unwrap());
    assert!(common::lit_pixels(&fg) > 3000, "the sphere fills the view");
    // The TOML directions are normalised again on load: at most a last-bit difference.
    let worst = fg.rgba.iter().zip(&ft.rgba).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
    assert!(worst <= 1, "TOML and glTF differ by {worst} steps");
    assert!(
        differing_pixels(&fg, &ft) <= 20,
        "{} pixels differ",
        differing_pixels(&fg, &ft)
    );
    // Bad values name themselves.
    let bad = |edit: &str| -> String {
        let p = dir.join("bad.toml");
        std::fs::write(
            &p,
            format!(
                "[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n{edit}\n[[object]]\nmesh = \"sphere\"\n"
            ),
        )
        .unwrap();
        Scene::load(&p).expect_err("refused").to_string()
    };
    assert!(bad("ortho = -1.0").contains("camera ortho"));
    assert!(bad("ortho = 1.0\nfar = inf").contains("camera far"));
    let spot = "[[light]]\ntype = \"spot\"\nposition = [1.0, 1.0, 1.0]\ndirection = [-1.0, -1.0, -1.0]";
    assert!(bad(&format!("{spot}\ninner_cone = 30.0\nouter_cone = 20.0")).contains("spot inner cone"));
    assert!(bad(&format!("{spot}\nouter_cone = 120.0")).contains("spot outer cone"));
    assert!(bad(&format!("{spot}\nrange = 3.0")).contains("range needs falloff"));
    assert!(bad(&format!("{spot}\nfalloff = \"inverse-square\"\nrange = 0.0")).contains("light range"));
    assert_clean(r);
}

/// A base colour texture read through `TEXCOORD_1` with a `KHR_texture_transform` gets the
/// transformed coordinates of that set; what is read but not drawn is one warning each.
#[test]
fn a_texture_reads_its_coordinate_set_through_its_transform_and_unread_features_are_named() {
    let dir = out_dir("gltf-uv");
    let mut b = Builder::new();
    let plane = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let pos = b.floats(&plane);
    let ix = b.indices(&[0, 1, 2]);
    let uv = |b: &mut Builder, v: &[[f32; 2]]| {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        b.accessor(&bytes, 5126, "VEC2", v.len(), json!({}))
    };
    let (uv0, uv1) = (
        uv(&mut b, &[[9.0, 9.0]; 3]),
        uv(&mut b, &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
    );
    let png = encoded(
        image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 100, 50, 255])),
        image::ImageFormat::Png,
    );
    let image = b.view(&png);
    let transform =
        json!({"offset": [0.5, 0.25], "rotation": std::f64::consts::FRAC_PI_2, "scale": [2.0, 3.0], "texCoord": 1});
    let doc = b.document(json!({
        "extensionsUsed": ["KHR_texture_transform"],
        "extensionsRequired": ["KHR_texture_transform"],
        "images": [{"bufferView": image, "mimeType": "image/png"}],
        "samplers": [{"wrapS": 33071, "magFilter": 9728}],
        "textures": [{"source": 0, "sampler": 0}],
        "materials": [{"alphaMode": "MASK", "normalTexture": {"index": 0}, "pbrMetallicRoughness": {"baseColorTexture": {
            "index": 0, "extensions": {"KHR_texture_transform": transform}}}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "TEXCOORD_0": uv0, "TEXCOORD_1": uv1},
            "indices": ix, "material": 0}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
    }));
    let s = Scene::from_gltf(&write(&dir, "uv.gltf", &doc)).unwrap();
    // u' = cos·sx·u + sin·sy·v + ox, v' = −sin·sx·u + cos·sy·v + oy with rotation π/2.
    let got = s.objects[0].mesh.texcoords.clone().unwrap();
    let want = [[0.5, 0.25], [0.5, -1.75], [3.5, 0.25]];
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g[0] - w[0]).abs() < 1e-6 && (g[1] - w[1]).abs() < 1e-6,
            "{got:?} != {want:?}"
        );
    }
    assert_eq!(s.objects[0].shading, Preset::Textured.shading());
    let warned = s.warnings.join("\n");
    assert!(
        warned.contains("a normal texture on other texture coordinates than the base colour's is not applied"),
        "no warning names the normal texture: {warned}"
    );
    assert_eq!(s.warnings.len(), 1, "one warning: {warned}");
    // The sampler's CLAMP_TO_EDGE along u and NEAREST magnification are kept.
    let sampling = s.objects[0].material.texture.as_ref().unwrap().sampling;
    assert_eq!(
        sampling.wrap,
        [ashade::scene::Wrap::ClampToEdge, ashade::scene::Wrap::Repeat]
    );
    assert!(sampling.nearest_mag && sampling.mipmaps == Some(true));
    assert_eq!(s.objects[0].material.alpha_cutoff, Some(0.5), "MASK's default cutoff");
}

/// A sphere whose positions, octahedral normals, exponential texture coordinates and indices
/// are all `EXT_meshopt_compression` views over a fallback buffer decodes to the mesh it
/// encodes; a corrupted stream is one located error.
#[test]
fn meshopt_compressed_views_decode_to_the_mesh_they_encode() {
    use base64::Engine as _;
    let dir = out_dir("gltf-meshopt");
    let m = ashade::mesh::uv_sphere(8).unwrap();
    let uv = m.texcoords.clone().unwrap();
    let n = m.positions.len();
    let normals4: Vec<[f32; 4]> = m.normals.iter().map(|v| [v[0], v[1], v[2], 0.0]).collect();
    let streams: [(Vec<u8>, usize, usize, &str, &str); 4] = [
        (
            meshopt::encode_vertex_buffer(&m.positions).unwrap(),
            12,
            n,
            "ATTRIBUTES",
            "NONE",
        ),
        (
            meshopt::encode_vertex_buffer(&meshopt::encode_filter_oct::<i16>(&normals4, 16)).unwrap(),
            8,
            n,
            "ATTRIBUTES",
            "OCTAHEDRAL",
        ),
        (
            meshopt::encode_vertex_buffer(&meshopt::encode_filter_exp(&uv, 24, meshopt::EncodeExpMode::Separate))
                .unwrap(),
            8,
            n,
            "ATTRIBUTES",
            "EXPONENTIAL",
        ),
        (
            meshopt::encode_index_buffer(&m.indices, n).unwrap(),
            4,
            m.indices.len(),
            "TRIANGLES",
            "NONE",
        ),
    ];
    let (mut packed, mut views, mut offset) = (Vec::new(), Vec::new(), 0);
    for (bytes, stride, count, mode, filter) in &streams {
        let mut view = json!({"buffer": 0, "byteOffset": offset, "byteLength": stride * count,
            "extensions": {"EXT_meshopt_compression": {"buffer": 1, "byteOffset": packed.len(),
                "byteLength": bytes.len(), "byteStride": stride, "count": count, "mode": mode, "filter": filter}}});
        if *mode == "ATTRIBUTES" {
            view["byteStride"] = json!(stride);
        }
        views.push(view);
        offset += stride * count;
        packed.extend_from_slice(bytes);
    }
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&packed)
    );
    let doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["EXT_meshopt_compression", "KHR_mesh_quantization"],
        "extensionsRequired": ["EXT_meshopt_compression", "KHR_mesh_quantization"],
        "buffers": [{"byteLength": offset, "extensions": {"EXT_meshopt_compression": {"fallback": true}}},
                    {"byteLength": packed.len(), "uri": uri}],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "type": "VEC3", "count": n, "min": [-1.0, -1.0, -1.0], "max": [1.0, 1.0, 1.0]},
            {"bufferView": 1, "componentType": 5122, "normalized": true, "type": "VEC3", "count": n},
            {"bufferView": 2, "componentType": 5126, "type": "VEC2", "count": n},
            {"bufferView": 3, "componentType": 5125, "type": "SCALAR", "count": m.indices.len()},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
    });
    let s = Scene::from_gltf(&write(&dir, "meshopt.gltf", &doc)).unwrap();
    let got = &s.objects[0].mesh;
    assert!(got.positions == m.positions, "positions decode exactly");
    // The index codec may rotate a triangle's vertices (keeping its winding).
    let canonical = |ix: &[u32]| -> Vec<[u32; 3]> {
        let rotations = |t: &[u32]| [[t[0], t[1], t[2]], [t[1], t[2], t[0]], [t[2], t[0], t[1]]];
        ix.chunks_exact(3)
            .map(|t| rotations(t).into_iter().min().unwrap())
            .collect()
    };
    assert!(
        canonical(&got.indices) == canonical(&m.indices),
        "the same triangles, same winding"
    );
    let close = |a: &[f32], b: &[f32], tol: f32| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol);
    let (gn, gt) = (
        got.normals.as_flattened(),
        got.texcoords.as_ref().unwrap().as_flattened(),
    );
    assert!(
        close(gn, m.normals.as_flattened(), 1e-3),
        "octahedral normals within 16 bits"
    );
    assert!(
        close(gt, uv.as_flattened(), 1e-6),
        "exponential coordinates within 24 bits"
    );
    // One corrupted byte in the index stream: refused at that view, never a panic.
    let mut bad = doc.clone();
    let mut broken = packed.clone();
    let at = broken.len() - 3;
    broken.truncate(at);
    bad["buffers"][1] = json!({"byteLength": broken.len(), "uri": format!(
        "data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&broken))});
    bad["bufferViews"][3]["extensions"]["EXT_meshopt_compression"]["byteLength"] = json!(streams[3].0.len() - 3);
    let e = Scene::from_gltf(&write(&dir, "broken.gltf", &bad))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bufferViews[3].extensions.EXT_meshopt_compression"), "{e}");
}

/// `KHR_materials_unlit` draws the base colour alone: every covered pixel is round(255 c_r),
/// lights or not, and the reference agrees.
#[test]
fn an_unlit_material_is_its_colour_alone() {
    let dir = out_dir("gltf-unlit");
    let mut b = Builder::new();
    let mut rest = mesh_json(&mut b, &ashade::mesh::cube(), [0.2, 0.6, 0.4]);
    rest["materials"][0]["extensions"] = json!({"KHR_materials_unlit": {}});
    rest["extensionsUsed"] = json!(["KHR_materials_unlit"]);
    let doc = merged(
        b.document(rest),
        json!({"nodes": [{"mesh": 0, "rotation": [0.3, 0.2, 0.0, 0.93]}], "scenes": [{"nodes": [0]}]}),
    );
    let mut s = Scene::from_gltf(&write(&dir, "unlit.gltf", &doc)).unwrap();
    assert_eq!(s.objects[0].shading.model, ashade::shading::Model::Unlit);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    s.size = (64, 64);
    let mut r = renderer();
    let f = r.render(&s).unwrap();
    let covered: Vec<&[u8]> = f.rgba.chunks_exact(4).filter(|p| p[..3] != [0, 0, 0]).collect();
    assert!(covered.len() > 500, "the cube is in view");
    assert!(covered.iter().all(|p| p[..3] == [51, 153, 102]), "one colour, c_r");
    let reference = ashade::reference::rasterize(&s);
    let c = reference.color.iter().find(|c| c.length() > 0.0).unwrap();
    assert!((*c - glam::DVec3::new(0.2, 0.6, 0.4)).length() < 1e-6, "{c:?}");
    assert_clean(r);
}

/// `alphaMode` MASK cuts a textured quad where its bilinear alpha falls below the cutoff, on
/// the GPU as in the reference; an untextured MASK below its cutoff draws nothing, and says so.
#[test]
fn an_alpha_mask_discards_what_the_reference_discards() {
    let dir = out_dir("gltf-mask");
    let mut b = Builder::new();
    let quad = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let (pos, nrm) = (b.floats(&quad), b.floats(&[[0.0, 0.0, 1.0]; 4]));
    let ix = b.indices(&[0, 1, 2, 0, 2, 3]);
    let uv = b.uvs(&[[0.0f32, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    // Texels: alpha 0 on the left, 255 on the right; bilinear with repeat, alpha ≥ 0.5 for
    // u in [0.5, 1]: the right half stays.
    let png = encoded(
        image::RgbaImage::from_fn(2, 1, |x, _| image::Rgba([220, 180, 40, if x == 0 { 0 } else { 255 }])),
        image::ImageFormat::Png,
    );
    let image = b.view(&png);
    let doc = b.document(json!({
        "images": [{"bufferView": image, "mimeType": "image/png"}],
        "textures": [{"source": 0}],
        "materials": [
            {"alphaMode": "MASK", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
            {"alphaMode": "MASK", "alphaCutoff": 0.7, "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 0.6]}},
        ],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv}, "indices": ix, "material": 0}]},
            {"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm}, "indices": ix, "material": 1}]},
        ],
        "nodes": [{"mesh": 0}, {"mesh": 1, "translation": [0.0, 0.0, 0.5]}],
        "scenes": [{"nodes": [0, 1]}],
    }));
    let mut s = Scene::from_gltf(&write(&dir, "mask.gltf", &doc)).unwrap();
    assert_eq!(s.objects.len(), 1, "the untextured quad below its cutoff is dropped");
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("draws nothing (first at meshes[1].primitives[0])")),
        "{:?}",
        s.warnings
    );
    s.size = (64, 64);
    let mut r = renderer();
    let f = r.render(&s).unwrap();
    let reference = ashade::reference::rasterize(&s);
    let (mut drawn, mut disagree) = (0, 0);
    for (k, c) in reference.covered.iter().enumerate() {
        let lit = f.rgba[4 * k..4 * k + 3] != [0, 0, 0];
        drawn += lit as usize;
        disagree += (lit != *c) as usize;
    }
    let quad_pixels = reference.covered.iter().filter(|c| **c).count();
    assert!(drawn > 300, "the right half is drawn ({drawn} pixels)");
    // Only the column where the filtered alpha crosses the cutoff may go either way.
    assert!(disagree <= 64, "{disagree} pixels disagree with the reference");
    let left = (0..64).flat_map(|y| (0..16).map(move |x| y * 64 + x));
    assert!(
        left.clone().all(|k| f.rgba[4 * k..4 * k + 3] == [0, 0, 0]),
        "the left edge is cut away"
    );
    assert!(quad_pixels < 64 * 64 / 2 + 64 * 2, "the reference cuts as much");
    assert_clean(r);
}

/// A texture's sampler is honoured: CLAMP_TO_EDGE past u = 1 matches the reference's
/// addressing, and a mipmapped minification filter averages a one-texel checker seen at a
/// quarter of its size to its mean, where the unmipmapped one aliases.
#[test]
fn a_sampler_clamps_as_the_reference_does_and_mipmaps_average_a_minified_checker() {
    let dir = out_dir("gltf-sampler");
    let quad = |b: &mut Builder, uv_max: f32| {
        let corners = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
        let (pos, nrm) = (b.floats(&corners), b.floats(&[[0.0, 0.0, 1.0]; 4]));
        let ix = b.indices(&[0, 1, 2, 0, 2, 3]);
        let uv = b.uvs(&[[0.0f32, uv_max], [uv_max, uv_max], [uv_max, 0.0], [0.0, 0.0]]);
        json!({"meshes": [{"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv},
            "indices": ix, "material": 0}]}], "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]})
    };
    let png = |img: image::RgbaImage| {
        let mut out = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
            .unwrap();
        out
    };
    let textured = |b: &mut Builder, image: Vec<u8>, sampler: Value, uv_max: f32| {
        let rest = quad(b, uv_max);
        let view = b.view(&image);
        merged(
            b.document(rest),
            json!({
                "images": [{"bufferView": view, "mimeType": "image/png"}],
                "samplers": [sampler],
                "textures": [{"source": 0, "sampler": 0}],
                "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
            }),
        )
    };
    let mut r = renderer();
    // Clamp: u runs to 2, so the right half repeats the last column instead of tiling.
    let ramp = png(image::RgbaImage::from_fn(4, 4, |x, y| {
        image::Rgba([60 * x as u8 + 40, 50 * y as u8 + 30, 90, 255])
    }));
    let clamp = json!({"wrapS": 33071, "wrapT": 33071, "minFilter": 9729, "magFilter": 9729});
    let mut s = Scene::from_gltf(&write(
        &dir,
        "clamp.gltf",
        &textured(&mut Builder::new(), ramp, clamp, 2.0),
    ))
    .unwrap();
    s.size = (64, 64);
    let f = r.render(&s).unwrap();
    let reference = ashade::reference::rasterize(&s);
    let mut worst = 0u8;
    for (k, c) in reference.color.iter().enumerate() {
        if reference.covered[k] {
            let want = [c.x, c.y, c.z].map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
            let got = &f.rgba[4 * k..4 * k + 3];
            worst = worst.max((0..3).map(|i| got[i].abs_diff(want[i])).max().unwrap());
        }
    }
    assert!(worst <= 4, "clamped sampling is {worst} steps from the reference");
    // Mipmaps: a 64² one-texel checker on a quad about 16 px across.
    let checker = png(image::RgbaImage::from_fn(64, 64, |x, y| {
        let v = if (x + y) % 2 == 0 { 255 } else { 0 };
        image::Rgba([v, v, v, 255])
    }));
    let mut spread = |min_filter: u32| {
        let sampler = json!({"minFilter": min_filter, "magFilter": 9729});
        let name = format!("checker-{min_filter}.gltf");
        let mut s = Scene::from_gltf(&write(
            &dir,
            &name,
            &textured(&mut Builder::new(), checker.clone(), sampler, 1.0),
        ))
        .unwrap();
        s.size = (64, 64);
        s.camera.eye *= 3.0;
        s.camera.far = f64::INFINITY;
        let f = r.render(&s).unwrap();
        let covered = ashade::reference::rasterize(&s).covered;
        let lit: Vec<f64> = (f.rgba.chunks_exact(4).zip(covered))
            .filter(|(_, c)| *c)
            .map(|(p, _)| p[0] as f64)
            .collect();
        let mean = lit.iter().sum::<f64>() / lit.len() as f64;
        let inner: Vec<f64> = lit.iter().copied().filter(|v| (v - mean).abs() > 32.0).collect();
        (lit.len(), inner.len())
    };
    let (n_mip, far_mip) = spread(9987);
    let (n_flat, far_flat) = spread(9729);
    assert!(n_mip > 100 && n_flat > 100, "the quad is in view");
    assert!(
        far_mip * 20 < n_mip,
        "mipmapped: {far_mip} of {n_mip} pixels far from the mean"
    );
    assert!(
        far_flat * 4 > n_flat,
        "unmipmapped aliases: only {far_flat} of {n_flat} far from the mean"
    );
    assert_clean(r);
}

/// `COLOR_0` multiplies the base colour factor per vertex: read as floats (RGB) and as
/// normalised bytes (RGBA, alpha unread), and drawn in every mode that reads c_r as the
/// reference draws it — face shading with its corners' mean at the centroid, Gouraud lit per
/// vertex with each vertex's own, per-pixel modes with the interpolated colour.
#[test]
fn vertex_colours_multiply_the_base_colour_as_the_reference_does() {
    let dir = out_dir("gltf-colors");
    let sphere = ashade::mesh::uv_sphere(16).unwrap();
    // A colour that varies over the sphere: its position mapped to [0.2, 1].
    let rgb: Vec<[f32; 3]> = sphere.positions.iter().map(|p| p.map(|c| 0.6 + 0.4 * c)).collect();
    let bytes: Vec<[u8; 4]> = rgb
        .iter()
        .map(|c| [c[0], c[1], c[2], 0.5].map(|v| (v * 255.0).round() as u8))
        .collect();
    let mut r = renderer();
    // (file, colours as normalised bytes, metallic): a metal's highlight is its base colour,
    // which COLOR_0 multiplies too.
    for (name, bytes_not_floats, metallic) in [("floats", false, 0.0), ("bytes", true, 0.0), ("metal", false, 1.0)] {
        let mut b = Builder::new();
        let mut rest = mesh_json(&mut b, &sphere, [0.9, 0.8, 0.7]);
        rest["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] = json!(metallic);
        rest["materials"][0]["pbrMetallicRoughness"]["roughnessFactor"] = json!(0.6);
        let colors = if bytes_not_floats {
            let raw: Vec<u8> = bytes.iter().flatten().copied().collect();
            b.accessor(&raw, 5121, "VEC4", bytes.len(), json!({"normalized": true}))
        } else {
            b.floats(&rgb)
        };
        rest["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(colors);
        let doc = merged(
            b.document(rest),
            json!({"nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}),
        );
        let mut s = Scene::from_gltf(&write(&dir, &format!("{name}.gltf"), &doc)).unwrap();
        assert!(s.warnings.is_empty(), "{name}: {:?}", s.warnings);
        let got = s.objects[0].mesh.colors.clone().expect("COLOR_0 read");
        let want: Vec<[f32; 3]> = match bytes_not_floats {
            true => bytes
                .iter()
                .map(|c| [c[0], c[1], c[2]].map(|v| v as f32 / 255.0))
                .collect(),
            false => rgb.clone(),
        };
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            assert!((0..3).all(|k| (g[k] - w[k]).abs() < 1e-6), "{name}: {g:?} != {w:?}");
        }
        s.size = (96, 96);
        let material = s.objects[0].material.clone();
        // Every preset that reads c_r or the highlight colour, and the lecture's shader
        // untextured, which the colour multiplies as its texture would. A metal has no c_r:
        // only its highlights take the colour.
        let lecture = (ashade::shading::Model::Lecture, Preset::Phong);
        let modes: Vec<(&str, Preset, Option<ashade::shading::Model>)> = match metallic > 0.0 {
            false => vec![
                ("flat", Preset::Flat, None),
                ("gouraud", Preset::Gouraud, None),
                ("phong", Preset::Phong, None),
                ("blinn-phong", Preset::BlinnPhong, None),
                ("gooch", Preset::Gooch, None),
                ("lecture", lecture.1, Some(lecture.0)),
            ],
            true => vec![
                ("phong", Preset::Phong, None),
                ("blinn-phong", Preset::BlinnPhong, None),
            ],
        };
        for (mode, preset, model) in modes {
            s.set_preset(preset);
            s.set_silhouettes(None);
            s.objects[0].material = material.clone();
            if let Some(m) = model {
                s.objects[0].shading.model = m;
            }
            let frame = r.render(&s).unwrap();
            common::assert_matches_reference(
                &format!("gltf-colors-{name}-{mode}"),
                &frame.to_rgb8(),
                &ashade::reference::rasterize(&s),
                4,
                1,
                0.01,
            );
            // The colours change the image: without them it is another one.
            let mut plain = s.clone();
            let mut mesh = (*plain.objects[0].mesh).clone();
            mesh.colors = None;
            plain.objects[0].mesh = std::sync::Arc::new(mesh);
            let differ = differing_pixels(&frame, &r.render(&plain).unwrap());
            let least = if metallic > 0.0 { 300 } else { 1000 };
            assert!(
                differ > least,
                "{name} {mode}: only {differ} pixels change with the colours"
            );
        }
    }
    assert_clean(r);
}

/// Morph targets at the default weights: the mesh's, or a node's own, which win; each
/// target's displacements times its weight added to the base. Animated weights keep the
/// targets for the GPU, from the defaults.
#[test]
fn morph_targets_are_drawn_at_their_default_weights() {
    let dir = out_dir("gltf-morph");
    let mut b = Builder::new();
    let base = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let pos = b.floats(&base);
    let ix = b.indices(&[0, 1, 2]);
    let up = b.floats(&[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 2.0, 0.0]]);
    let out = b.floats(&[[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
    let scalars = |b: &mut Builder, v: &[f32]| {
        let bytes: Vec<u8> = v.iter().flat_map(|c| c.to_le_bytes()).collect();
        b.accessor(&bytes, 5126, "SCALAR", v.len(), json!({"min": [0.0], "max": [1.0]}))
    };
    let (times, keys) = (scalars(&mut b, &[0.0, 1.0]), scalars(&mut b, &[0.0, 0.0, 1.0, 1.0]));
    let rest = json!({
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos}, "indices": ix,
            "targets": [{"POSITION": up}, {"POSITION": out}]}], "weights": [0.5, 0.25]}],
        "nodes": [{"mesh": 0}, {"mesh": 0, "weights": [1.0, 0.0], "translation": [5.0, 0.0, 0.0]}],
        "scenes": [{"nodes": [0, 1]}],
    });
    let s = Scene::from_gltf(&write(&dir, "morph.gltf", &b.document(rest.clone()))).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // The node at x = 5 has weights of its own.
    let positions = |own: bool| {
        let o = s.objects.iter().find(|o| (o.transform.w_axis.x == 5.0) == own).unwrap();
        let mut p = o.mesh.positions.clone();
        p.sort_by(|a, b| a.partial_cmp(b).unwrap());
        p
    };
    // The mesh's weights: (1,0,0) + 0.25·(4,0,0) and (0,1,0) + 0.5·(0,2,0).
    assert_eq!(
        positions(false),
        vec![[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [2.0, 0.0, 0.0]]
    );
    assert_eq!(positions(true), vec![[0.0, 0.0, 0.0], [0.0, 3.0, 0.0], [1.0, 0.0, 0.0]]);
    let animated = merged(
        rest,
        json!({"animations": [{"samplers": [{"input": times, "output": keys}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}]}]}),
    );
    // Animated, node 0's weights move on the GPU from their defaults; node 1 keeps its own,
    // applied on load.
    let s = Scene::from_gltf(&write(&dir, "animated.gltf", &b.document(animated))).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let (moving, still) = (&s.objects[0], &s.objects[1]);
    assert_eq!(moving.morph, Some([0.5, 0.25, 0.0, 0.0]));
    assert_eq!(moving.mesh.positions, base.to_vec(), "the base, unmorphed");
    assert!(still.morph.is_none() && still.mesh.morphs.is_none());
    assert_eq!(
        s.at_frame(15).objects[0].morph,
        Some([0.5, 0.5, 0.0, 0.0]),
        "half way to (1, 1)"
    );
}

/// Animated morph weights on the GPU: a sphere stretched up by one target and out along x by
/// the other, their weights going from 0 to 1 and 0.5 over a second. At t = 0.5 s the pole is at y = 1.25,
/// worked by hand, and the frame matches the reference's f64 morph in every mode that lights
/// per pixel or per vertex, more than 1,000 pixels away from the rest shape.
#[test]
fn animated_morph_weights_move_the_vertices_on_the_gpu_as_the_reference_does() {
    let dir = out_dir("gltf-morph-animated");
    let sphere = ashade::mesh::uv_sphere(24).unwrap();
    let mut b = Builder::new();
    let rest = mesh_json(&mut b, &sphere, [0.3, 0.6, 0.8]);
    // Each target's displacement and the normal's change to the ellipsoid's normal.
    let target = |scale: [f32; 3]| -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
        let moved = sphere
            .positions
            .iter()
            .map(|p| std::array::from_fn(|c| p[c] * (scale[c] - 1.0)));
        let turned = sphere.positions.iter().zip(&sphere.normals).map(|(p, n)| {
            let e = DVec3::from_array(std::array::from_fn(|c| (p[c] / scale[c]) as f64)).normalize();
            std::array::from_fn(|c| e[c] as f32 - n[c])
        });
        (moved.collect(), turned.collect())
    };
    let mut targets = Vec::new();
    for scale in [[1.0, 1.5, 1.0], [1.4, 1.0, 1.0]] {
        let (d, n) = target(scale);
        targets.push(json!({"POSITION": b.floats(&d), "NORMAL": b.floats(&n)}));
    }
    let scalars = |b: &mut Builder, v: &[f32]| {
        let bytes: Vec<u8> = v.iter().flat_map(|c| c.to_le_bytes()).collect();
        b.accessor(&bytes, 5126, "SCALAR", v.len(), json!({"min": [0.0], "max": [1.0]}))
    };
    let (times, keys) = (scalars(&mut b, &[0.0, 1.0]), scalars(&mut b, &[0.0, 0.0, 1.0, 0.5]));
    let mut rest = rest;
    rest["meshes"][0]["primitives"][0]["targets"] = json!(targets);
    let doc = merged(
        b.document(rest),
        json!({"nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
            "animations": [{"samplers": [{"input": times, "output": keys}],
                "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}]}]}),
    );
    let mut s = Scene::from_gltf(&write(&dir, "stretch.gltf", &doc)).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    s.size = (128, 128);
    s.camera.eye = DVec3::new(0.0, 0.0, 5.0);
    let half = s.at_frame(15);
    let o = &half.objects[0];
    assert!(o.morphed() && o.morph == Some([0.5, 0.25, 0.0, 0.0]));
    let pole = o.mesh.positions.iter().position(|p| *p == [0.0, 1.0, 0.0]).unwrap();
    let posed = o.posed_mesh().position(pole);
    assert!(
        (posed - DVec3::new(0.0, 1.25, 0.0)).length() < 1e-6,
        "the pole at {posed}"
    );
    // Lit per face, the face normal changes by its provoking vertex's normal change, which is
    // not the morphed face's: 3/255 apart at most here.
    let mut r = renderer();
    posed_frames_match_the_reference(&mut r, &s, 15, "morph", 4);
    // Without NORMAL, a target's normal change is that of its shape's averaged normals: the
    // first target alone at weight 1 turns the normals to the stretched sphere's, the
    // ellipsoid's own within what averaging faces gives (0.02 here).
    let mut bare = doc.clone();
    let primitive = &mut bare["meshes"][0]["primitives"][0];
    primitive["attributes"].as_object_mut().unwrap().remove("NORMAL");
    for t in primitive["targets"].as_array_mut().unwrap() {
        t.as_object_mut().unwrap().remove("NORMAL");
    }
    let b = Scene::from_gltf(&write(&dir, "bare.gltf", &bare)).unwrap();
    let m = &b.objects[0].mesh;
    let got = m.posed(Some([1.0, 0.0, 0.0, 0.0]), None);
    let worst = (m.positions.iter().zip(&got.normals))
        .map(|(p, g)| {
            let e = DVec3::new(p[0] as f64, p[1] as f64 / 1.5, p[2] as f64).normalize();
            (DVec3::from_array(g.map(f64::from)) - e).length()
        })
        .fold(0.0, f64::max);
    assert!(worst < 0.02, "the posed normals are {worst} from the ellipsoid's");
    posed_frames_match_the_reference(&mut r, &b, 15, "morph-bare", 4);
    // Five animated targets are more than the GPU's four: the default weights, and a warning.
    let mut five = doc.clone();
    let t = five["meshes"][0]["primitives"][0]["targets"][0].clone();
    (0..3).for_each(|_| {
        five["meshes"][0]["primitives"][0]["targets"]
            .as_array_mut()
            .unwrap()
            .push(t.clone())
    });
    let f = Scene::from_gltf(&write(&dir, "five.gltf", &five)).unwrap();
    assert!(f.objects[0].morph.is_none(), "drawn at the default weights");
    assert!(
        f.warnings
            .iter()
            .any(|w| w.contains("more than 4 targets are not applied")),
        "{:?}",
        f.warnings
    );
    assert_clean(r);
}

/// Frame `k` of `s`'s animation in every mode that lights per pixel or per vertex, and flat:
/// each moves more than 1,000 pixels from frame 0 and matches the reference's f64 pose, flat
/// within `flat` (its faces there may be biased, so no signed mean is held for it).
fn posed_frames_match_the_reference(r: &mut ashade::Renderer, s: &Scene, k: u32, what: &str, flat: u8) {
    let rest = r.render(&s.at_frame(0)).unwrap();
    for p in [
        Preset::BlinnPhong,
        Preset::Phong,
        Preset::Gouraud,
        Preset::Gooch,
        Preset::Flat,
    ] {
        let mut m = s.at_frame(k);
        m.set_preset(p);
        let f = r.render(&m).unwrap();
        let moved = differing_pixels(&f, &rest);
        assert!(moved > 1000, "{what}, {p:?}: the pose moves {moved} pixels");
        let (name, reference) = (format!("{what}-{}", p.name()), ashade::reference::rasterize(&m));
        match p {
            Preset::Flat => {
                common::assert_matches(&name, &f.to_rgb8(), &reference.to_rgb8(), flat, 1, 0.02);
            }
            _ => {
                common::assert_matches_reference(&name, &f.to_rgb8(), &reference, 2, 1, 0.02);
            }
        }
    }
}

/// The skinned arm of `lab/gltf-skinned.py` (its docstring gives the rig): the mesh node's own
/// transform is ignored, the tip lands where the joints' matrices put it by hand at t = 0.5 s,
/// and the GPU's skinning matches the reference's f64 skinning in every mode that lights the
/// moved normals, changing more than 1,000 pixels against the rest pose.
#[test]
fn a_skinned_arm_bends_as_its_joints_say_and_matches_the_reference() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/skinned.gltf");
    let mut s = Scene::from_gltf(&path).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    s.size = (128, 128);
    let o = &s.objects[0];
    assert!(
        o.skinned() && o.transform == DMat4::IDENTITY,
        "the node's translation is not used"
    );
    let half = s.at_frame(15); // 0.5 s at 30 fps: the shoulder at 30°, the elbow at 60°
    let tip = ashade::mesh::Mesh::position(
        &half.objects[0].posed_mesh(),
        o.mesh.positions.iter().position(|p| p[1] == 2.0).unwrap(),
    );
    let (elbow, shoulder) = (60f64.to_radians(), 30f64.to_radians());
    let want = DVec3::new(-elbow.sin() * shoulder.cos(), elbow.cos(), elbow.sin() * shoulder.sin());
    assert!((tip - want).length() < 1e-6, "the tip at {tip}, by hand {want}");
    // Flat shading lights a face on its provoking vertex, whose skin turns the rest face
    // normal; the reference's is the posed triangle's own. They part where a face's corners
    // follow different joints (the elbow): by up to 44/255 here.
    let mut r = renderer();
    posed_frames_match_the_reference(&mut r, &s, 15, "skinned", 48);
    // A bad rig is refused where it is wrong.
    let dir = out_dir("gltf-skin");
    let doc: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let e = refused(&dir, "one-joint.gltf", &doc, |d| d["skins"][0]["joints"] = json!([1]));
    assert!(
        e.contains("meshes[0].primitives[0].attributes.JOINTS_0: joint 1 is past the 1 joints"),
        "{e}"
    );
    let e = refused(&dir, "float-joints.gltf", &doc, |d| {
        d["accessors"][2]["componentType"] = json!(5126)
    });
    assert!(e.contains("JOINTS_0: joints must be unsigned bytes or shorts"), "{e}");
    let e = refused(&dir, "short-ibm.gltf", &doc, |d| {
        d["skins"][0]["joints"] = json!([1, 2, 1])
    });
    assert!(
        e.contains("skins[0].inverseBindMatrices: 2 matrices for 3 joints"),
        "{e}"
    );
    // Joints on a node that does not skin are not read: the mesh draws rigid, silently.
    let mut rigid = doc.clone();
    rigid["nodes"][0].as_object_mut().unwrap().remove("skin");
    rigid["accessors"][3].as_object_mut().unwrap().remove("bufferView"); // zero weights
    let r2 = Scene::from_gltf(&write(&dir, "rigid.gltf", &rigid)).unwrap();
    assert!(
        r2.warnings.is_empty() && r2.objects[0].mesh.skin.is_none(),
        "{:?}",
        r2.warnings
    );
    // Skinned, a vertex no joint weighs follows the first joint, with one note.
    let zeros = merged(rigid, json!({"nodes": doc["nodes"].clone()}));
    let z = Scene::from_gltf(&write(&dir, "zero-weights.gltf", &zeros)).unwrap();
    assert!(z.objects[0].skinned(), "{:?}", z.warnings);
    let said: Vec<_> = z.warnings.iter().filter(|w| w.contains("no joint weight")).collect();
    assert_eq!(said.len(), 1, "{:?}", z.warnings);
    assert!(said[0].contains("WEIGHTS_0 (1749 vertices)"), "{}", said[0]);
    // Gooch's silhouettes are found in the rest pose: not drawn on a skinned mesh, and said.
    let mut g = half.clone();
    g.set_preset(Preset::Gooch);
    assert!(
        g.warnings
            .iter()
            .any(|w| w.contains("silhouettes are not applied here")),
        "{:?}",
        g.warnings
    );
    assert_clean(r);
}

// docs/gltf.md's rows, each expected value from the specification's formula written out here
// (never from the loader's own functions): these pin the mappings the reference reads too.

/// One triangle in the XY plane with normals and texture coordinates, and its accessors.
fn triangle(b: &mut Builder) -> Value {
    let pos = b.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let nrm = b.floats(&[[0.0, 0.0, 1.0]; 3]);
    let uv: Vec<u8> = [[0.0f32, 0.0], [1.0, 0.0], [0.0, 1.0]]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let uv = b.accessor(&uv, 5126, "VEC2", 3, json!({}));
    let ix = b.indices(&[0, 1, 2]);
    json!({"attributes": {"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv}, "indices": ix})
}

/// c_r = base (1 − metallic), F0 = 0.04 (1 − metallic) + base · metallic, p = 2/α² − 2 with
/// α = roughness², within 1..=10⁴, at four materials; doubleSided and unlit as stated.
#[test]
fn materials_map_by_the_specifications_formulas_at_several_inputs() {
    let dir = out_dir("gltf-rule-materials");
    let mut b = Builder::new();
    let primitive = triangle(&mut b);
    let inputs = [
        ([0.8f32, 0.5, 0.2], 0.0f32, 1.0f32),
        ([0.9, 0.45, 0.3], 0.4, 0.45),
        ([0.2, 0.6, 0.9], 1.0, 0.3),
        ([1.0, 1.0, 1.0], 0.25, 0.05),
    ];
    let materials: Vec<Value> = (inputs.iter().enumerate())
        .map(|(k, (base, metallic, roughness))| {
            json!({"doubleSided": k == 1, "pbrMetallicRoughness": {
                "baseColorFactor": [base[0], base[1], base[2], 1.0],
                "metallicFactor": metallic, "roughnessFactor": roughness}})
        })
        .chain([json!({"extensions": {"KHR_materials_unlit": {}},
            "pbrMetallicRoughness": {"baseColorFactor": [0.3, 0.2, 0.1, 1.0], "metallicFactor": 1.0}})])
        .collect();
    let meshes: Vec<Value> = (0..materials.len())
        .map(|k| json!({"primitives": [merged(primitive.clone(), json!({"material": k}))]}))
        .collect();
    let nodes: Vec<Value> = (0..materials.len()).map(|k| json!({"mesh": k})).collect();
    let doc = b.document(json!({
        "extensionsUsed": ["KHR_materials_unlit"],
        "materials": materials, "meshes": meshes, "nodes": nodes,
        "scenes": [{"nodes": (0..materials.len()).collect::<Vec<_>>()}],
    }));
    let s = Scene::from_gltf(&write(&dir, "materials.gltf", &doc)).unwrap();
    assert_eq!(s.objects.len(), 5);
    let close = |a: [f32; 3], b: [f64; 3]| (0..3).all(|i| (a[i] as f64 - b[i]).abs() < 1e-6);
    for (k, (base, metallic, roughness)) in inputs.iter().enumerate() {
        let m = &s.objects[k].material;
        let (base, metallic, roughness) = (base.map(f64::from), *metallic as f64, *roughness as f64);
        let c_r = base.map(|c| c * (1.0 - metallic));
        let f0 = base.map(|c| 0.04 * (1.0 - metallic) + c * metallic);
        let alpha = roughness * roughness;
        let p = (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 1e4);
        assert!(close(m.color, c_r), "material {k}: c_r {:?}, want {c_r:?}", m.color);
        assert!(close(m.specular, f0), "material {k}: F0 {:?}, want {f0:?}", m.specular);
        assert!(
            (m.shininess as f64 - p).abs() <= 1e-4 * p,
            "material {k}: p {}, want {p}",
            m.shininess
        );
        assert_eq!(s.objects[k].shading, Preset::BlinnPhong.shading(), "material {k}");
        // Single-sided materials leave the choice to culling (`None`).
        assert_eq!(
            s.objects[k].double_sided,
            (k == 1).then_some(true),
            "material {k}: doubleSided"
        );
    }
    // Worked by hand: roughness 0.45 gives α = 0.2025 and p = 2/0.04100625 − 2 = 46.77…;
    // 1 gives p = 0, kept at 1; 0.05 gives 319 998, kept at 10⁴.
    let p: Vec<f32> = (0..4).map(|k| s.objects[k].material.shininess).collect();
    assert!((p[1] - 46.7728).abs() < 1e-3 && p[0] == 1.0 && p[3] == 1e4, "{p:?}");
    // Unlit: the base colour itself, whatever its metalness, per pixel.
    let unlit = &s.objects[4];
    assert!(
        close(unlit.material.color, [0.3, 0.2, 0.1]),
        "{:?}",
        unlit.material.color
    );
    assert_eq!(unlit.shading.model, ashade::shading::Model::Unlit);
}

/// KHR_lights_punctual: c_l = colour × intensity; point and spot lights fall off as 1/d²
/// within `range`; a spot's cone angles are its radians in degrees; every light shines down
/// its node's −Z (here turned +90° about X, so toward +Y).
#[test]
fn lights_map_colour_times_intensity_their_range_and_their_cones_in_degrees() {
    let dir = out_dir("gltf-rule-lights");
    let mut b = Builder::new();
    let primitive = triangle(&mut b);
    let h = 0.5f64.sqrt();
    let turned = [h, 0.0, 0.0, h];
    let doc = b.document(json!({
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "directional", "color": [1.0, 0.5, 0.25], "intensity": 2.0},
            {"type": "point", "color": [0.2, 0.4, 0.8], "intensity": 5.0},
            {"type": "spot", "color": [1.0, 1.0, 0.5], "intensity": 4.0, "range": 5.0,
             "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.6}},
        ]}},
        "meshes": [{"primitives": [primitive]}],
        "nodes": [
            {"mesh": 0},
            {"rotation": turned, "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"translation": [1.0, 2.0, 3.0], "extensions": {"KHR_lights_punctual": {"light": 1}}},
            {"translation": [0.0, -1.0, 0.0], "rotation": turned, "extensions": {"KHR_lights_punctual": {"light": 2}}},
        ],
        "scenes": [{"nodes": [0, 1, 2, 3]}],
    }));
    let s = Scene::from_gltf(&write(&dir, "lights.gltf", &doc)).unwrap();
    use ashade::scene::{Falloff, Light};
    let near = |a: DVec3, b: [f64; 3]| (a - DVec3::from_array(b)).length() < 1e-6;
    let [Light::Directional { direction, color: c0 }, Light::Point {
        position,
        color: c1,
        falloff: f1,
    }, Light::Spot {
        position: p2,
        direction: d2,
        inner_deg,
        outer_deg,
        color: c2,
        falloff: f2,
    }] = s.lights[..]
    else {
        panic!("a distant, a point and a spot light: {:?}", s.lights);
    };
    // Rotating −Z by +90° about X: (0, −(−1)·sin 90°, −cos 90°) = (0, 1, 0); a distant
    // light's direction points toward the light, against where it shines.
    assert!(near(direction, [0.0, -1.0, 0.0]), "{direction:?}");
    assert_eq!(c0, [2.0, 1.0, 0.5]);
    assert!(near(position, [1.0, 2.0, 3.0]), "{position:?}");
    assert_eq!(c1, [0.2f32 * 5.0, 0.4f32 * 5.0, 0.8f32 * 5.0]);
    assert_eq!(f1, Falloff::InverseSquare { range: None });
    assert!(near(p2, [0.0, -1.0, 0.0]) && near(d2, [0.0, 1.0, 0.0]), "{p2:?} {d2:?}");
    let degrees = |r: f64| r * 180.0 / std::f64::consts::PI;
    assert!((inner_deg - degrees(0.3)).abs() < 1e-5, "inner {inner_deg}");
    assert!((outer_deg - degrees(0.6)).abs() < 1e-5, "outer {outer_deg}");
    assert_eq!(c2, [4.0, 4.0, 2.0]);
    assert_eq!(f2, Falloff::InverseSquare { range: Some(5.0) });
}

/// CUBICSPLINE per the specification: p(t) = (2u³ − 3u² + 1) p₀ + (u³ − 2u² + u) Δt b₀ +
/// (−2u³ + 3u²) p₁ + (u³ − u²) Δt a₁, the tangents scaled by the key interval Δt (here 2 s).
#[test]
fn a_cubic_spline_scales_its_tangents_by_the_key_interval() {
    let dir = out_dir("gltf-rule-cubic");
    let mut b = Builder::new();
    let primitive = triangle(&mut b);
    let floats = |b: &mut Builder, v: &[f32], kind: &str, n: usize, extra: Value| {
        let bytes: Vec<u8> = v.iter().flat_map(|c| c.to_le_bytes()).collect();
        b.accessor(&bytes, 5126, kind, n, extra)
    };
    let times = floats(&mut b, &[0.0, 2.0], "SCALAR", 2, json!({"min": [0.0], "max": [2.0]}));
    // (in-tangent, value, out-tangent) per key, along x: key 0 (0, 0, 1.5), key 1 (−0.5, 1, 0).
    #[rustfmt::skip]
    let keys = floats(&mut b, &[
        0.0, 0.0, 0.0,  0.0, 0.0, 0.0,  1.5, 0.0, 0.0,
        -0.5, 0.0, 0.0,  1.0, 0.0, 0.0,  0.0, 0.0, 0.0,
    ], "VEC3", 6, json!({}));
    let doc = b.document(json!({
        "meshes": [{"primitives": [primitive]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "animations": [{"samplers": [{"input": times, "output": keys, "interpolation": "CUBICSPLINE"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}]}],
    }));
    let mut s = Scene::from_gltf(&write(&dir, "cubic.gltf", &doc)).unwrap();
    s.fps = 4.0;
    let spline = |t: f64| {
        let (dt, u) = (2.0, t / 2.0);
        let (p0, b0, p1, a1) = (0.0, 1.5, 1.0, -0.5);
        (2.0 * u * u * u - 3.0 * u * u + 1.0) * p0
            + (u * u * u - 2.0 * u * u + u) * dt * b0
            + (-2.0 * u * u * u + 3.0 * u * u) * p1
            + (u * u * u - u * u) * dt * a1
    };
    // Worked by hand at 0.5 s and 1.5 s: 0.625 and 1.125.
    assert!((spline(0.5) - 0.625).abs() < 1e-12 && (spline(1.5) - 1.125).abs() < 1e-12);
    for frame in 0..=8 {
        let x = s.at_frame(frame).objects[0].transform.w_axis.x;
        let want = spline(frame as f64 / 4.0);
        assert!((x - want).abs() < 1e-6, "frame {frame}: x {x}, want {want}");
    }
}

/// Each sampler's wrap codes map one to one: 10497 REPEAT, 33071 CLAMP_TO_EDGE, 33648
/// MIRRORED_REPEAT, along s and t.
#[test]
fn sampler_wrap_codes_map_one_to_one() {
    let dir = out_dir("gltf-rule-samplers");
    let mut b = Builder::new();
    let primitive = triangle(&mut b);
    let png = encoded(
        image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 100, 50, 255])),
        image::ImageFormat::Png,
    );
    let image = b.view(&png);
    let codes = [(10497, 33071), (33648, 10497), (33071, 33648)];
    let doc = b.document(json!({
        "images": [{"bufferView": image, "mimeType": "image/png"}],
        "samplers": codes.iter().map(|(s, t)| json!({"wrapS": s, "wrapT": t})).collect::<Vec<_>>(),
        "textures": (0..3).map(|k| json!({"source": 0, "sampler": k})).collect::<Vec<_>>(),
        "materials": (0..3).map(|k| json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": k}}}))
            .collect::<Vec<_>>(),
        "meshes": (0..3).map(|k| json!({"primitives": [merged(primitive.clone(), json!({"material": k}))]}))
            .collect::<Vec<_>>(),
        "nodes": (0..3).map(|k| json!({"mesh": k})).collect::<Vec<_>>(),
        "scenes": [{"nodes": [0, 1, 2]}],
    }));
    let s = Scene::from_gltf(&write(&dir, "samplers.gltf", &doc)).unwrap();
    use ashade::scene::Wrap::{ClampToEdge, MirroredRepeat, Repeat};
    let wraps: Vec<_> = (s.objects.iter())
        .map(|o| o.material.texture.as_ref().unwrap().sampling.wrap)
        .collect();
    assert_eq!(
        wraps,
        [
            [Repeat, ClampToEdge],
            [MirroredRepeat, Repeat],
            [ClampToEdge, MirroredRepeat]
        ]
    );
}

/// Strips and fans become the triangles the specification lists (strip triangle i: v_i,
/// v_{i+1+i%2}, v_{i+2−i%2}; fan: v_{i+1}, v_{i+2}, v_0), each keeping its winding: every
/// face of a flat quad faces +Z as its first does.
#[test]
fn strips_and_fans_give_the_specifications_triangles_and_windings() {
    let dir = out_dir("gltf-rule-strips");
    for (mode, corners, want) in [
        (
            5,
            [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]],
            [[0, 1, 2], [1, 3, 2]],
        ),
        (
            6,
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
            [[1, 2, 0], [2, 3, 0]],
        ),
    ] {
        let mut b = Builder::new();
        let pos = b.floats(&corners);
        let ix = b.indices(&[0, 1, 2, 3]);
        let doc = b.document(json!({
            "meshes": [{"primitives": [{"attributes": {"POSITION": pos}, "indices": ix, "mode": mode}]}],
            "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
        }));
        let s = Scene::from_gltf(&write(&dir, &format!("mode-{mode}.gltf"), &doc)).unwrap();
        let m = &s.objects[0].mesh;
        let triangles: Vec<[[f32; 3]; 3]> = m
            .indices
            .chunks_exact(3)
            .map(|t| [0, 1, 2].map(|k| m.positions[t[k] as usize]))
            .collect();
        let expected: Vec<[[f32; 3]; 3]> = want.iter().map(|t| t.map(|k| corners[k])).collect();
        assert_eq!(triangles.len(), 2, "mode {mode}");
        for (got, want) in triangles.iter().zip(&expected) {
            // The same triangle, up to where it starts (which keeps its winding).
            let rotations = [0, 1, 2].map(|r| [0, 1, 2].map(|k| got[(k + r) % 3]));
            assert!(rotations.contains(want), "mode {mode}: {got:?}, want {want:?}");
            let [a, b, c] = got.map(|p| DVec3::from_array(p.map(f64::from)));
            assert!((b - a).cross(c - a).z > 0.0, "mode {mode}: {got:?} faces away");
        }
    }
}

/// The default scene is `scene`'s (else the first, else every root node); the first camera
/// in node order views it, whatever its index among the cameras; an animation holds its first
/// key before it and its last after.
#[test]
fn the_default_scene_the_first_camera_in_node_order_and_held_keys() {
    let dir = out_dir("gltf-rule-scene");
    let mut b = Builder::new();
    let primitive = triangle(&mut b);
    let bytes = |v: &[f32]| v.iter().flat_map(|c| c.to_le_bytes()).collect::<Vec<u8>>();
    let times = b.accessor(
        &bytes(&[1.0, 2.0]),
        5126,
        "SCALAR",
        2,
        json!({"min": [1.0], "max": [2.0]}),
    );
    let keys = b.accessor(&bytes(&[3.0, 0.0, 0.0, 5.0, 0.0, 0.0]), 5126, "VEC3", 2, json!({}));
    let doc = |scene: Option<usize>| {
        let mut d = b.document(json!({
            "meshes": [{"primitives": [primitive.clone()]}],
            "cameras": [
                {"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}},
                {"type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.1}},
            ],
            "nodes": [
                {"camera": 1, "translation": [0.0, 0.0, 7.0]},
                {"camera": 0, "translation": [0.0, 0.0, 9.0]},
                {"mesh": 0, "translation": [10.0, 0.0, 0.0]},
                {"mesh": 0},
            ],
            "scenes": [{"nodes": [0, 1, 2]}, {"nodes": [0, 1, 3]}],
            "animations": [{"samplers": [{"input": times, "output": keys}],
                "channels": [{"sampler": 0, "target": {"node": 3, "path": "translation"}}]}],
        }));
        if let Some(k) = scene {
            d["scene"] = json!(k);
        }
        d
    };
    let first = Scene::from_gltf(&write(&dir, "first.gltf", &doc(None))).unwrap();
    assert_eq!(first.objects.len(), 1);
    assert_eq!(first.objects[0].transform.w_axis.x, 10.0, "no `scene`: the first scene");
    // Node 0 holds camera 1: the first camera in node order.
    assert_eq!(
        (first.camera.eye.z, first.camera.fov_y_deg),
        (7.0, (0.9f32 as f64).to_degrees())
    );
    let mut second = Scene::from_gltf(&write(&dir, "second.gltf", &doc(Some(1)))).unwrap();
    assert_eq!(second.objects.len(), 1, "`scene`: 1, node 3 alone");
    second.fps = 2.0;
    // Frames 0..=6 at 2 fps: held at 3 until 1 s, 3 → 5 over 1..2 s, held at 5 after.
    let xs: Vec<f64> = (0..=6)
        .map(|k| second.at_frame(k).objects[0].transform.w_axis.x)
        .collect();
    assert_eq!(xs, [3.0, 3.0, 3.0, 4.0, 5.0, 5.0, 5.0]);
}

/// A `baseColorFactor` multiplies its texture in linear light, and the product is stored as
/// 8-bit sRGB again: texel 200 under a factor 0.5 is round(255 · enc(0.5 · dec(200/255))).
#[test]
fn a_base_colour_factor_scales_its_texture_in_linear_light() {
    let dir = out_dir("gltf-rule-factor");
    let mut b = Builder::new();
    let primitive = triangle(&mut b);
    let png = encoded(
        image::RgbaImage::from_pixel(1, 1, image::Rgba([200, 200, 10, 255])),
        image::ImageFormat::Png,
    );
    let image = b.view(&png);
    let doc = b.document(json!({
        "images": [{"bufferView": image, "mimeType": "image/png"}],
        "textures": [{"source": 0}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
            "baseColorFactor": [0.5, 1.0, 0.25, 1.0]}}],
        "meshes": [{"primitives": [merged(primitive, json!({"material": 0}))]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
    }));
    let s = Scene::from_gltf(&write(&dir, "factor.gltf", &doc)).unwrap();
    // IEC 61966-2-1.
    let dec = |c: f64| {
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let enc = |l: f64| {
        if l <= 0.0031308 {
            12.92 * l
        } else {
            1.055 * l.powf(1.0 / 2.4) - 0.055
        }
    };
    let want = |texel: u8, factor: f64| (255.0 * enc(factor * dec(texel as f64 / 255.0))).round() as u8;
    let t = s.objects[0].material.texture.as_ref().unwrap();
    // 200 · 0.5 in linear light is 146, not 100 (what scaling the encoded value would give).
    assert_eq!(want(200, 0.5), 146);
    assert_eq!(&t.rgba[..4], &[want(200, 0.5), 200, want(10, 0.25), 255]);
    assert!(t.srgb, "a base colour texture is sRGB");
}

/// An index past the primitive's vertices names `….indices`, the index and the count.
#[test]
fn an_index_past_the_vertices_is_refused_at_its_accessor() {
    let dir = out_dir("gltf-rule-index");
    let mut b = Builder::new();
    let pos = b.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let ix = b.indices(&[0, 1, 99]);
    let doc = b.document(json!({
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos}, "indices": ix}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
    }));
    let e = Scene::from_gltf(&write(&dir, "index.gltf", &doc))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("meshes[0].primitives[0].indices") && e.contains("index 99") && e.contains("past the 3 vertices"),
        "{e}"
    );
}

/// Nine lights placed: the first 8 in node order are drawn, with one warning saying so.
#[test]
fn the_first_eight_lights_in_node_order_are_drawn() {
    let dir = out_dir("gltf-rule-lights-limit");
    let mut b = Builder::new();
    let primitive = triangle(&mut b);
    let lights: Vec<Value> = (1..=9)
        .map(|k| json!({"type": "point", "color": [1.0, 1.0, 1.0], "intensity": k as f64}))
        .collect();
    // Node k + 1 holds light 8 − k: node order and light order run opposite ways.
    let nodes: Vec<Value> = std::iter::once(json!({"mesh": 0}))
        .chain((0..9).map(|k| {
            json!({"translation": [k as f64, 0.0, 1.0],
            "extensions": {"KHR_lights_punctual": {"light": 8 - k}}})
        }))
        .collect();
    let doc = b.document(json!({
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": lights}},
        "meshes": [{"primitives": [primitive]}],
        "nodes": nodes,
        "scenes": [{"nodes": (0..10).collect::<Vec<_>>()}],
    }));
    let s = Scene::from_gltf(&write(&dir, "nine.gltf", &doc)).unwrap();
    // Nodes 1..=8 hold lights 8..=1, whose intensities are 9..=2.
    let intensities: Vec<f32> = s.lights.iter().map(|l| l.color()[0]).collect();
    assert_eq!(intensities, [9.0, 8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0]);
    let said: Vec<&String> = s.warnings.iter().filter(|w| w.contains("lights are placed")).collect();
    assert_eq!(said.len(), 1, "{:?}", s.warnings);
    assert!(
        said[0].contains("9 lights") && said[0].contains("first 8"),
        "{}",
        said[0]
    );
}

/// An accessor without a `bufferView` reads as zeros, with its sparse values on top (glTF
/// 2.0 §5.1.2; gltf-json's `non_sparse_accessor_without_buffer_view.gltf`): here a morph
/// target whose displacements are all zero but one vertex's, and vertex colours of zeros.
#[test]
fn an_accessor_without_a_buffer_view_reads_as_zeros_with_its_sparse_values() {
    let dir = out_dir("gltf-rule-zeros");
    let mut b = Builder::new();
    let pos = b.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let ix = b.indices(&[0, 1, 2]);
    let sparse_ix = b.view(&1u32.to_le_bytes());
    let sparse_v = b.view(
        &[0.5f32, 0.0, 0.0]
            .iter()
            .flat_map(|c| c.to_le_bytes())
            .collect::<Vec<u8>>(),
    );
    let mut doc = b.document(json!({
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "COLOR_0": 3}, "indices": ix,
            "targets": [{"POSITION": 2}]}], "weights": [1.0]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
    }));
    let accessors = doc["accessors"].as_array_mut().unwrap();
    accessors.push(json!({"componentType": 5126, "type": "VEC3", "count": 3,
        "sparse": {"count": 1, "indices": {"bufferView": sparse_ix, "componentType": 5125},
            "values": {"bufferView": sparse_v}}}));
    accessors.push(json!({"componentType": 5126, "type": "VEC3", "count": 3}));
    let s = Scene::from_gltf(&write(&dir, "zeros.gltf", &doc)).unwrap();
    let mut p = s.objects[0].mesh.positions.clone();
    p.sort_by(|a, b| a.partial_cmp(b).unwrap());
    // Vertex 1 moved by its sparse displacement (0.5, 0, 0); the others by zero.
    assert_eq!(p, vec![[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.5, 0.0, 0.0]]);
    let colours = s.objects[0].mesh.colors.clone().expect("COLOR_0 is read");
    assert!(colours.iter().all(|c| *c == [0.0; 3]), "{colours:?}");
    // No bytes bound such an accessor's count: a huge one is refused, not allocated.
    doc["accessors"][3]["count"] = json!(1u64 << 28);
    let e = Scene::from_gltf(&write(&dir, "huge-zeros.gltf", &doc))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("accessors[3].count") && e.contains("without a bufferView"),
        "{e}"
    );
}

/// `EXT_texture_webp` is read (the `image` crate's WebP decoder), its image drawn over the
/// texture's fallback; `KHR_draco_mesh_compression` and `KHR_texture_basisu`, when required,
/// are refused at `extensionsRequired` with what to run instead; when only used, the fallback
/// is drawn with one warning each.
#[test]
fn webp_is_read_and_draco_and_basisu_fall_back_or_say_what_to_run() {
    let dir = out_dir("gltf-rule-extensions");
    let mut b = Builder::new();
    let primitive = triangle(&mut b);
    let texels = |rgba: [u8; 4]| image::RgbaImage::from_pixel(2, 2, image::Rgba(rgba));
    let png = b.view(&encoded(texels([10, 20, 30, 255]), image::ImageFormat::Png));
    let webp = b.view(&encoded(texels([200, 100, 50, 255]), image::ImageFormat::WebP));
    let doc = |extension: &str, required: bool| {
        let mut d = b.document(json!({
            "extensionsUsed": [extension],
            "images": [{"bufferView": png, "mimeType": "image/png"}, {"bufferView": webp, "mimeType": "image/webp"}],
            "textures": [{"source": 0, "extensions": {extension: {"source": 1}}}],
            "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
            "meshes": [{"primitives": [merged(primitive.clone(), json!({"material": 0}))]}],
            "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
        }));
        if required {
            d["extensionsRequired"] = json!([extension]);
        }
        d
    };
    let texel = |s: &Scene| s.objects[0].material.texture.as_ref().unwrap().rgba[..4].to_vec();
    let s = Scene::from_gltf(&write(&dir, "webp.gltf", &doc("EXT_texture_webp", true))).unwrap();
    assert_eq!(texel(&s), [200, 100, 50, 255], "the WebP image, not the PNG fallback");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // Only used: the fallback PNG, with a warning.
    let s = Scene::from_gltf(&write(&dir, "basisu.gltf", &doc("KHR_texture_basisu", false))).unwrap();
    assert_eq!(texel(&s), [10, 20, 30, 255], "the fallback image");
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("KHR_texture_basisu is used but not decoded")),
        "{:?}",
        s.warnings
    );
    let e = Scene::from_gltf(&write(&dir, "basisu-required.gltf", &doc("KHR_texture_basisu", true)))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("extensionsRequired") && e.contains("gltf-transform ktxdecompress"),
        "{e}"
    );
    let mut draco = doc("KHR_draco_mesh_compression", true);
    draco["textures"] = json!([{"source": 0}]);
    let e = Scene::from_gltf(&write(&dir, "draco.gltf", &draco))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("extensionsRequired") && e.contains("gltf-transform meshopt"),
        "{e}"
    );
    // Only used: the primitive carries the extension and its uncompressed fallback.
    draco["extensionsRequired"] = json!([]);
    draco["meshes"][0]["primitives"][0]["extensions"] =
        json!({"KHR_draco_mesh_compression": {"bufferView": png, "attributes": {"POSITION": 0}}});
    let s = Scene::from_gltf(&write(&dir, "draco-used.gltf", &draco)).unwrap();
    assert_eq!(
        s.objects[0].mesh.positions.len(),
        3,
        "the uncompressed fallback is drawn"
    );
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("KHR_draco_mesh_compression is used but not decoded")),
        "{:?}",
        s.warnings
    );
    // A Draco primitive whose accessors hold no data of their own has nothing to fall back on.
    let position = draco["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize;
    draco["accessors"][position]
        .as_object_mut()
        .unwrap()
        .remove("bufferView");
    let e = Scene::from_gltf(&write(&dir, "draco-empty.gltf", &draco))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("meshes[0].primitives[0]")
            && e.contains("no uncompressed fallback")
            && e.contains("gltf-transform meshopt"),
        "{e}"
    );
}

/// `emissiveFactor` × `KHR_materials_emissive_strength` is added to the shaded colour before
/// the clamp, in every mode: under black lights and no ambient a black material shows the
/// emissive colour alone, round(255 · (0.2, 0.1, 0.3) · 2) = (102, 51, 153) (Gooch, whose
/// cool-to-warm colours need no light, aside); lit, each mode matches the reference.
#[test]
fn the_emissive_colour_is_added_in_every_mode() {
    let dir = out_dir("gltf-rule-emissive");
    let mut b = Builder::new();
    let sphere = ashade::mesh::uv_sphere(24).unwrap();
    let mut rest = textured_mesh_json(&mut b, &sphere, [0.0; 3]);
    rest["materials"][0]["emissiveFactor"] = json!([0.2, 0.1, 0.3]);
    rest["materials"][0]["extensions"] = json!({"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}});
    let doc = merged(
        b.document(rest),
        json!({"extensionsUsed": ["KHR_materials_emissive_strength"], "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}),
    );
    let mut s = Scene::from_gltf(&write(&dir, "emissive.gltf", &doc)).unwrap();
    assert_eq!(s.objects[0].material.emissive, [0.4, 0.2, 0.6]);
    s.size = (64, 64);
    let mut r = renderer();
    for preset in Preset::ALL {
        let mut lit = s.clone();
        lit.set_preset(preset);
        lit.fill_missing_textures();
        let mut dark = lit.clone();
        dark.ambient = [0.0; 3];
        for l in &mut dark.lights {
            if let ashade::scene::Light::Directional { color, .. } = l {
                *color = [0.0; 3];
            }
        }
        let f = r.render(&dark).unwrap();
        let covered: Vec<&[u8]> = f.rgba.chunks_exact(4).filter(|p| p[..3] != [0, 0, 0]).collect();
        // Gooch's cool and warm colours do not need light: it is held to the reference alone.
        if preset == Preset::Gooch {
            assert!(covered.len() > 500);
        } else {
            assert!(
                covered.len() > 500,
                "{preset:?}: the sphere is in view ({} pixels)",
                covered.len()
            );
            assert!(
                covered.iter().all(|p| p[..3] == [102, 51, 153]),
                "{preset:?}: a pixel other than the emissive colour: {:?}",
                covered.iter().find(|p| p[..3] != [102, 51, 153])
            );
        }
        let name = format!("emissive-{}", preset.name());
        common::assert_matches_reference(
            &name,
            &r.render(&lit).unwrap().to_rgb8(),
            &ashade::reference::rasterize(&lit),
            2,
            1,
            0.01,
        );
    }
    assert_clean(r);
}

/// Node order is depth first, each node before its children and siblings as listed, for
/// objects, cameras and lights alike: roots [2, 0], node 2's children [3, 1].
#[test]
fn node_order_is_depth_first_with_siblings_as_listed() {
    let dir = out_dir("gltf-rule-order");
    let mut b = Builder::new();
    let primitive = triangle(&mut b);
    let node = |x: f64, extra: Value| merged(json!({"mesh": 0, "translation": [x, 0.0, 0.0]}), extra);
    let light = |k: usize| json!({"extensions": {"KHR_lights_punctual": {"light": k}}});
    let doc = b.document(json!({
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": (1..=4)
            .map(|k| json!({"type": "point", "intensity": k as f64})).collect::<Vec<_>>()}},
        "cameras": (0..4).map(|_| json!({"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}))
            .collect::<Vec<_>>(),
        "meshes": [{"primitives": [primitive]}],
        "nodes": [
            node(0.0, merged(light(0), json!({"camera": 0}))),
            node(1.0, merged(light(1), json!({"camera": 1}))),
            node(2.0, merged(light(2), json!({"camera": 2, "children": [3, 1]}))),
            node(3.0, merged(light(3), json!({"camera": 3}))),
        ],
        "scenes": [{"nodes": [2, 0]}],
    }));
    let s = Scene::from_gltf(&write(&dir, "order.gltf", &doc)).unwrap();
    // Nodes 2, 3, 1, 0: node k sits at x = k (a child's x adds its parent's 2).
    let xs: Vec<f64> = s.objects.iter().map(|o| o.transform.w_axis.x).collect();
    assert_eq!(xs, [2.0, 5.0, 3.0, 0.0]);
    let eyes: Vec<f64> = s.cameras.iter().map(|c| c.1.eye.x).collect();
    assert_eq!(eyes, [2.0, 5.0, 3.0, 0.0]);
    // Node k holds light k, whose intensity is k + 1.
    let intensities: Vec<f32> = s.lights.iter().map(|l| l.color()[0]).collect();
    assert_eq!(intensities, [3.0, 4.0, 2.0, 1.0]);
}

/// A normal-mapped sphere (no TANGENT: MikkTSpace's), its map a smooth bump pattern read
/// through a linear sampler, with and without a base colour texture: every mode lit per pixel
/// matches the reference's perturbed normals, and the map moves more than 1,000 pixels
/// against the same sphere without it. Gouraud and flat draw it smooth, and say so once,
/// naming the material. A file's own TANGENT is read as given (normalised).
#[test]
fn a_normal_map_turns_the_per_pixel_normal_as_the_reference_does() {
    let dir = out_dir("gltf-normal-map");
    let sphere = ashade::mesh::uv_sphere(24).unwrap();
    let bumps = image::RgbaImage::from_fn(64, 64, |x, y| {
        let (u, v) = ((x as f64 + 0.5) / 64.0, (y as f64 + 0.5) / 64.0);
        let tau = std::f64::consts::TAU;
        let n = glam::DVec3::new(0.6 * (tau * 4.0 * u).sin(), 0.6 * (tau * 3.0 * v).cos(), 1.0).normalize();
        let c = (n + 1.0) * 0.5 * 255.0;
        image::Rgba([c.x.round() as u8, c.y.round() as u8, c.z.round() as u8, 255])
    });
    let checker = image::RgbaImage::from_fn(8, 8, |x, y| match (x + y) % 2 {
        0 => image::Rgba([230, 200, 120, 255]),
        _ => image::Rgba([120, 160, 220, 255]),
    });
    let document = |normal: bool, base: bool, tangents: Option<&[[f32; 4]]>| {
        let mut b = Builder::new();
        let mut rest = textured_mesh_json(&mut b, &sphere, [0.8, 0.7, 0.6]);
        let floats = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|c| c.to_le_bytes()).collect() };
        if let Some(t) = tangents {
            let flat: Vec<f32> = t.iter().flatten().copied().collect();
            let t = b.accessor(&floats(&flat), 5126, "VEC4", t.len(), json!({}));
            rest["meshes"][0]["primitives"][0]["attributes"]["TANGENT"] = json!(t);
        }
        let images = [bumps.clone(), checker.clone()].map(|i| b.view(&encoded(i, image::ImageFormat::Png)));
        rest["materials"][0]["name"] = json!("bumpy");
        rest["materials"][0]["pbrMetallicRoughness"]["roughnessFactor"] = json!(0.5);
        if normal {
            rest["materials"][0]["normalTexture"] = json!({"index": 0, "scale": 0.8});
        }
        if base {
            rest["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 1});
        }
        merged(
            b.document(rest),
            json!({
                "images": images.map(|v| json!({"bufferView": v, "mimeType": "image/png"})),
                // Linear, no mipmaps: level 0, as the reference filters.
                "samplers": [{"minFilter": 9729, "magFilter": 9729}],
                "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 0}],
                "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
            }),
        )
    };
    let load = |name: &str, doc: &Value| {
        let mut s = Scene::from_gltf(&write(&dir, name, doc)).unwrap();
        s.size = (96, 96);
        s.lights = vec![ashade::scene::Light::Directional {
            direction: DVec3::new(-0.5, 0.6, 1.0).normalize(),
            color: [1.0; 3],
        }];
        s
    };
    let mut r = renderer();
    for base in [false, true] {
        let mapped = load(&format!("mapped-{base}.gltf"), &document(true, base, None));
        let plain = load(&format!("plain-{base}.gltf"), &document(false, base, None));
        let object = &mapped.objects[0];
        assert!(object.normal_mapped(), "base texture {base}: the map is applied");
        let t = object.mesh.tangents.as_ref().expect("MikkTSpace's tangents");
        assert!(t.iter().all(|t| t[3].abs() == 1.0));
        let mut presets = vec![Preset::Phong, Preset::BlinnPhong, Preset::Gooch];
        if base {
            presets.push(Preset::Textured);
        }
        // As imported (Blinn-Phong, or the lecture's textured shader), then each per-pixel mode.
        let mut scenes = vec![("as imported".to_string(), mapped.clone(), plain.clone())];
        for p in presets {
            let (mut m, mut q) = (mapped.clone(), plain.clone());
            m.set_preset(p);
            q.set_preset(p);
            assert!(m.objects[0].normal_mapped(), "{p:?}");
            scenes.push((p.name(), m, q));
        }
        for (what, m, q) in scenes {
            let (fm, fq) = (r.render(&m).unwrap(), r.render(&q).unwrap());
            let moved = differing_pixels(&fm, &fq);
            assert!(
                moved > 1000,
                "{what}, base texture {base}: the map moves {moved} pixels"
            );
            common::assert_matches_reference(
                &format!("normal-map-{what}-{base}"),
                &fm.to_rgb8(),
                &ashade::reference::rasterize(&m),
                2,
                1,
                0.02,
            );
        }
        // Per vertex or per face: drawn as without the map, with one warning for the file.
        for p in [Preset::Gouraud, Preset::Flat] {
            let (mut m, mut q) = (mapped.clone(), plain.clone());
            m.set_preset(p);
            m.set_preset(p);
            q.set_preset(p);
            assert!(!m.objects[0].normal_mapped());
            let said: Vec<&String> = m.warnings.iter().filter(|w| w.contains("normal texture")).collect();
            assert_eq!(said.len(), 1, "{p:?}: {:?}", m.warnings);
            assert!(
                said[0].contains("materials[0] \"bumpy\"") && said[0].contains("mapped-"),
                "{}",
                said[0]
            );
            assert_eq!(
                differing_pixels(&r.render(&m).unwrap(), &r.render(&q).unwrap()),
                0,
                "{p:?}"
            );
        }
    }
    // A file's TANGENT is used as given, normalised: here +x everywhere with w = −1.
    let given = vec![[2.0f32, 0.0, 0.0, -1.0]; sphere.positions.len()];
    let s = load("given.gltf", &document(true, false, Some(&given)));
    let t = s.objects[0].mesh.tangents.as_ref().unwrap();
    assert!(t.iter().all(|t| *t == [1.0, 0.0, 0.0, -1.0]), "{:?}", t[0]);
    assert_clean(r);
}

/// The map's +Y is up in the image (glTF's v runs down it), worked by hand: a quad facing the
/// eye, its image upright (v = 0 at the top edge), its map one texel tilted toward the image's
/// top. MikkTSpace's tangent there is +x with w = +1, as exporters write TANGENT. Lit from
/// above, the mapped quad is brighter than the plain one; lit from below, darker; and the same
/// under a node that mirrors x (its determinant negative), where a bitangent taken as n × T
/// alone would turn the other way.
#[test]
fn a_normal_maps_green_is_up_in_the_image_and_stays_up_under_a_mirror() {
    let dir = out_dir("gltf-normal-up");
    let document = |normal: bool, mirror: bool| {
        let mut b = Builder::new();
        let corners = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
        let (pos, nrm) = (b.floats(&corners), b.floats(&[[0.0, 0.0, 1.0]; 4]));
        let ix = b.indices(&[0, 1, 2, 0, 2, 3]);
        let uv = b.uvs(&[[0.0f32, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]);
        // (2 rgb − 1) ≈ (0, 0.8, 0.41): tilted toward the image's top.
        let up = encoded(
            image::RgbaImage::from_pixel(2, 2, image::Rgba([128, 230, 180, 255])),
            image::ImageFormat::Png,
        );
        let image = b.view(&up);
        let mut material = json!({"pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0}});
        if normal {
            material["normalTexture"] = json!({"index": 0});
        }
        let scale = if mirror { [-1.0, 1.0, 1.0] } else { [1.0; 3] };
        b.document(json!({
            "images": [{"bufferView": image, "mimeType": "image/png"}],
            "textures": [{"source": 0}],
            "materials": [material],
            "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv},
                "indices": ix, "material": 0}]}],
            "nodes": [{"mesh": 0, "scale": scale}],
            "scenes": [{"nodes": [0]}],
        }))
    };
    let mut r = renderer();
    for mirror in [false, true] {
        let load = |normal: bool, from: f64| {
            let name = format!("quad-{normal}-{mirror}.gltf");
            let mut s = Scene::from_gltf(&write(&dir, &name, &document(normal, mirror))).unwrap();
            s.size = (32, 32);
            s.ambient = [0.0; 3];
            s.lights = vec![ashade::scene::Light::Directional {
                direction: DVec3::new(0.0, from, 0.4).normalize(),
                color: [1.0; 3],
            }];
            s
        };
        let t = load(true, 1.0).objects[0].mesh.tangents.clone().unwrap();
        assert!(t.iter().all(|t| (t[0] - 1.0).abs() < 1e-6 && t[3] == 1.0), "{t:?}");
        let centre = |s: &Scene, r: &mut ashade::Renderer| r.render(s).unwrap().to_rgb8().get_pixel(16, 16)[1];
        for (from, brighter) in [(1.0, true), (-1.0, false)] {
            let (mapped, plain) = (load(true, from), load(false, from));
            let (m, p) = (centre(&mapped, &mut r), centre(&plain, &mut r));
            assert_eq!(
                m > p,
                brighter,
                "mirror {mirror}, light from y = {from}: mapped {m}, plain {p}"
            );
            let expected = ashade::reference::rasterize(&mapped).to_rgb8().get_pixel(16, 16)[1];
            assert!(
                m.abs_diff(expected) <= 1,
                "mirror {mirror}: {m} against the reference's {expected}"
            );
        }
    }
    assert_clean(r);
}

/// glTF's metallic-roughness, occlusion and emissive textures, per pixel on a sphere: the
/// maps (a metal band, a roughness ramp, an occluded band, a glowing spot) match the
/// reference's per-pixel mapping in every mode that reads them, and move more than 1,000
/// pixels against the same sphere with its factors alone. On load, `occlusionTexture.strength`
/// s is applied to the map's R as 1 + s (ao − 1) (128 at s = 0.5: round(255 · 0.7510) = 192),
/// the base colour factor stays exact where there is no base texture, and a map on another
/// coordinate set is left out with a warning. Gouraud and the lecture's shader draw without, and say so.
#[test]
fn material_maps_drive_c_r_f0_p_and_the_ambient_and_emissive_terms_per_pixel() {
    let dir = out_dir("gltf-material-maps");
    let sphere = ashade::mesh::uv_sphere(24).unwrap();
    let (w, h) = (32u32, 32u32);
    let metal_rough = image::RgbaImage::from_fn(w, h, |x, y| {
        let metal = if (x / 4) % 2 == 1 { 255 } else { 0 };
        image::Rgba([0, (40 + 6 * y) as u8, metal, 255])
    });
    let occlusion = image::RgbaImage::from_fn(w, h, |_, y| {
        let ao = if (12..20).contains(&y) { 128 } else { 255 };
        image::Rgba([ao, ao, ao, 255])
    });
    let glow = image::RgbaImage::from_fn(w, h, |x, y| {
        let on = (20..26).contains(&x) && (10..18).contains(&y);
        image::Rgba(if on { [255, 200, 60, 255] } else { [0, 0, 0, 255] })
    });
    let document = |maps: bool, other_set: bool| {
        let mut b = Builder::new();
        let mut rest = textured_mesh_json(&mut b, &sphere, [0.8, 0.5, 0.3]);
        let images = [metal_rough.clone(), occlusion.clone(), glow.clone()]
            .map(|i| json!({"bufferView": b.view(&encoded(i, image::ImageFormat::Png)), "mimeType": "image/png"}));
        let m = &mut rest["materials"][0];
        m["name"] = json!("banded");
        m["pbrMetallicRoughness"]["metallicFactor"] = json!(1.0);
        m["pbrMetallicRoughness"]["roughnessFactor"] = json!(0.9);
        m["emissiveFactor"] = json!([0.6, 0.6, 0.6]);
        if maps {
            m["pbrMetallicRoughness"]["metallicRoughnessTexture"] = json!({"index": 0});
            m["occlusionTexture"] = json!({"index": 1, "strength": 0.5});
            m["emissiveTexture"] = json!({"index": 2, "texCoord": if other_set { 1 } else { 0 }});
        }
        merged(
            b.document(rest),
            json!({
                "images": images,
                "samplers": [{"minFilter": 9729, "magFilter": 9729}],
                "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 0}, {"source": 2, "sampler": 0}],
                "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
            }),
        )
    };
    let load = |name: &str, doc: &Value| {
        let mut s = Scene::from_gltf(&write(&dir, name, doc)).unwrap();
        s.size = (96, 96);
        s.ambient = [0.3; 3];
        s.lights = vec![ashade::scene::Light::Directional {
            direction: DVec3::new(-0.4, 0.5, 1.0).normalize(),
            color: [1.0; 3],
        }];
        s
    };
    let mapped = load("maps.gltf", &document(true, false));
    let plain = load("factors.gltf", &document(false, false));
    let o = &mapped.objects[0];
    let maps = o.material.maps.as_ref().expect("the maps are read");
    assert!(o.material_mapped() && o.shading.textured, "{:?}", o.shading);
    assert_eq!(maps.base, [0.8, 0.5, 0.3], "no base texture: the factor, exact");
    assert_eq!(
        o.material.color, [0.0; 3],
        "the factors' c_r, for modes without the maps"
    );
    assert_eq!((maps.metallic, maps.roughness), (1.0, 0.9));
    assert_eq!(maps.occlusion.rgba[4 * (16 * 32 + 3)], 192, "1 + 0.5 (128/255 − 1)");
    assert_eq!(maps.occlusion.rgba[0], 255);
    assert!(maps.emissive.srgb && !maps.metal_roughness.srgb && !maps.occlusion.srgb);
    let mut r = renderer();
    // As imported (Blinn-Phong), then the other models that read c_r, F0 and p per pixel.
    let model = |mut s: Scene, m: ashade::shading::Model| {
        for o in &mut s.objects {
            o.shading.model = m;
        }
        s
    };
    use ashade::shading::Model;
    for m in [Model::BlinnPhong, Model::Phong, Model::Lambert, Model::Gooch] {
        let (with, without) = (model(mapped.clone(), m), model(plain.clone(), m));
        assert!(with.objects[0].material_mapped());
        let f = r.render(&with).unwrap();
        let moved = differing_pixels(&f, &r.render(&without).unwrap());
        assert!(moved > 1000, "{m:?}: the maps move {moved} pixels");
        common::assert_matches_reference(
            &format!("maps-{m:?}"),
            &f.to_rgb8(),
            &ashade::reference::rasterize(&with),
            2,
            1,
            0.02,
        );
        // Worked by hand, not through the reference: B is metalness, so under Lambert a
        // texel of a metal band (B = 255, metallicFactor 1; bands 4 texels wide) has c_r = 0
        // and, away from the glowing spot, draws black; the bands between (B = 0) draw
        // c_r = base, lit.
        if m == Model::Lambert {
            let uv = with.objects[0].mesh.texcoords.clone().unwrap();
            let (mut black, mut lit) = (0, 0);
            for (y, x) in (0..96u32).flat_map(|y| (0..96u32).map(move |x| (y, x))) {
                let Some((_, hit)) = ashade::reference::trace_pixel(&with, x, y) else {
                    continue;
                };
                let corners = with.objects[0].mesh.triangle(hit.triangle);
                let at = |k: usize| -> f64 { corners.iter().zip(hit.bary).map(|(&i, w)| w * uv[i][k] as f64).sum() };
                let (tx, ty) = ((at(0) * 32.0).rem_euclid(32.0), (at(1) * 32.0).rem_euclid(32.0));
                if (19.0..27.0).contains(&tx) && (9.0..19.0).contains(&ty) {
                    continue; // the glowing spot
                }
                let (texel, px) = (tx % 8.0, f.to_rgb8().get_pixel(x, y).0);
                if (4.5..7.5).contains(&texel) {
                    assert_eq!(px, [0, 0, 0], "a metal texel ({texel:.1}) at ({x}, {y})");
                    black += 1;
                } else if (0.5..3.5).contains(&texel) {
                    assert!(
                        px.iter().all(|&c| c > 0),
                        "a dielectric texel ({texel:.1}) at ({x}, {y}): {px:?}"
                    );
                    lit += 1;
                }
            }
            assert!(
                black > 100 && lit > 100,
                "{black} metal and {lit} dielectric pixels seen"
            );
        }
    }
    // Lit per vertex, or by the lecture's shader: drawn without them, and said once each.
    for (preset, why) in [
        (Preset::Gouraud, "vertex lighting has no per-pixel material"),
        (Preset::Textured, "the lecture's shader has no c_r, F0 or p"),
    ] {
        let mut s = mapped.clone();
        s.set_preset(preset);
        assert!(!s.objects[0].material_mapped());
        let said: Vec<&String> = s.warnings.iter().filter(|w| w.contains(why)).collect();
        assert_eq!(said.len(), 1, "{preset:?}: {:?}", s.warnings);
        assert!(said[0].contains("materials[0] \"banded\""), "{}", said[0]);
        r.render(&s).unwrap();
    }
    // The emissive texture on TEXCOORD_1, the others on 0: it alone is left out, and named.
    let s = load("other-set.gltf", &document(true, true));
    assert!(
        s.objects[0].material.maps.as_ref().unwrap().emissive.width == 1,
        "left out: white"
    );
    let warned = s.warnings.join("\n");
    assert!(
        warned.contains("a material texture on other texture coordinates than the mesh's is not applied")
            && warned.contains("materials[0].emissiveTexture"),
        "{warned}"
    );
    assert_clean(r);
}

/// `alphaMode` BLEND, worked by hand with unlit colours: an opaque green quad, a blue one
/// (alpha 0.4) in front of it and a red one (alpha 0.5) in front of that, the red listed
/// first. Drawn back to front whatever the file's order, where all three overlap the pixel is
/// 0.5 red + 0.5 (0.4 blue + 0.6 green) = (0.5, 0.3, 0.2); the other order would give
/// (0.3, 0.3, 0.4). The frame matches the reference, which composites the same way, and a
/// textured layer's alpha multiplies the factor's; the layers move more than 1,000 pixels
/// against the same file drawn opaque; `--explain` names the blended pipeline, and a scene
/// without blending has none.
#[test]
fn blended_layers_composite_back_to_front_over_the_opaque_surfaces() {
    let dir = out_dir("gltf-blend");
    let document = |mode: &str, textured: bool| {
        let mut b = Builder::new();
        let mut quad = |lo: f32, hi: f32, z: f32| {
            let p = [[lo, lo, z], [hi, lo, z], [hi, hi, z], [lo, hi, z]];
            let (pos, nrm) = (b.floats(&p), b.floats(&[[0.0, 0.0, 1.0]; 4]));
            let uv = b.uvs(&[[0.0f32, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]);
            (pos, nrm, uv, b.indices(&[0, 1, 2, 0, 2, 3]))
        };
        let quads = [quad(-0.6, 0.9, 0.5), quad(-0.9, 0.3, 0.25), quad(-1.0, 1.0, 0.0)];
        // Alpha 255 on the left half of the image, 64 on the right (nearest, clamped).
        let png = encoded(
            image::RgbaImage::from_fn(2, 1, |x, _| image::Rgba([255, 255, 255, if x == 0 { 255 } else { 64 }])),
            image::ImageFormat::Png,
        );
        let image = b.view(&png);
        let unlit = json!({"KHR_materials_unlit": {}});
        let mut red = json!({"alphaMode": mode, "extensions": unlit,
            "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.0, 0.0, 0.5]}});
        if textured {
            red["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0});
        }
        let materials = json!([
            red,
            {"alphaMode": mode, "extensions": unlit, "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 1.0, 0.4]}},
            {"extensions": unlit, "pbrMetallicRoughness": {"baseColorFactor": [0.0, 1.0, 0.0, 1.0]}},
        ]);
        let meshes: Vec<Value> = (quads.iter().enumerate())
            .map(|(k, (pos, nrm, uv, ix))| {
                json!({"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv},
                    "indices": ix, "material": k}]})
            })
            .collect();
        b.document(json!({
            "extensionsUsed": ["KHR_materials_unlit"],
            "images": [{"bufferView": image, "mimeType": "image/png"}],
            "samplers": [{"magFilter": 9728, "minFilter": 9728, "wrapS": 33071, "wrapT": 33071}],
            "textures": [{"source": 0, "sampler": 0}],
            "materials": materials,
            "meshes": meshes,
            "nodes": [{"mesh": 0}, {"mesh": 1}, {"mesh": 2}],
            "scenes": [{"nodes": [0, 1, 2]}],
        }))
    };
    let load = |name: &str, mode: &str, textured: bool| {
        let mut s = Scene::from_gltf(&write(&dir, name, &document(mode, textured))).unwrap();
        s.size = (96, 96);
        s.camera = ashade::scene::Camera::default();
        s
    };
    let (blended, opaque) = (load("blend.gltf", "BLEND", false), load("opaque.gltf", "OPAQUE", false));
    assert_eq!(blended.blend_order(), [1, 0], "the blue quad, farther, first");
    let mut r = renderer();
    let f = r.render(&blended).unwrap();
    // The pixel at world (0, 0): inside all three quads.
    let px = f.to_rgb8().get_pixel(48, 48).0;
    for (got, want) in px.iter().zip([127.5, 76.5, 51.0]) {
        assert!((*got as f64 - want).abs() <= 1.0, "{px:?}, not (0.5, 0.3, 0.2) · 255");
    }
    let moved = differing_pixels(&f, &r.render(&opaque).unwrap());
    assert!(moved > 1000, "blending moves {moved} pixels");
    let reference = ashade::reference::rasterize(&blended);
    common::assert_matches_reference("blend", &f.to_rgb8(), &reference, 2, 1, 0.02);
    let textured = load("blend-textured.gltf", "BLEND", true);
    let t = r.render(&textured).unwrap();
    assert!(
        differing_pixels(&t, &f) > 500,
        "the texture's alpha changes the red layer"
    );
    common::assert_matches_reference(
        "blend-textured",
        &t.to_rgb8(),
        &ashade::reference::rasterize(&textured),
        2,
        1,
        0.02,
    );
    let mut named = |s: &Scene| {
        let plan = r.plan(s, ashade::PrepareOptions::default()).unwrap();
        plan.pipelines
            .iter()
            .filter(|p| p.name.contains("blended back to front"))
            .count()
    };
    assert_eq!((named(&blended), named(&opaque)), (1, 0));
    // A closed translucent sphere, single-sided in the file: its back faces show through its
    // front ones (never culled), composited in index order, as the reference does.
    let mut b = Builder::new();
    let sphere = ashade::mesh::uv_sphere(16).unwrap();
    let mut rest = mesh_json(&mut b, &sphere, [0.9, 0.6, 0.2]);
    rest["materials"][0]["alphaMode"] = json!("BLEND");
    rest["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"][3] = json!(0.5);
    let doc = merged(
        b.document(rest),
        json!({"nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}),
    );
    let mut glass = Scene::from_gltf(&write(&dir, "glass.gltf", &doc)).unwrap();
    glass.size = (64, 64);
    let plan = r.plan(&glass, ashade::PrepareOptions::default()).unwrap();
    assert_eq!(plan.culling[0].1.cull, ashade::Cull::None, "{plan}");
    let f = r.render(&glass).unwrap().to_rgb8();
    common::assert_matches_reference("blend-sphere", &f, &ashade::reference::rasterize(&glass), 2, 1, 0.02);
    assert_clean(r);
}

/// The README's glTF picture, assets/models/features.gltf (lab/gltf-features.py), is read as
/// authored: its sphere normal- and material-mapped, its pane blended, and it renders clean.
#[test]
fn the_gallerys_features_asset_is_read_as_authored() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/features.gltf");
    let mut s = Scene::open(&path, false).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let (sphere, pane) = (&s.objects[0], &s.objects[1]);
    assert!(sphere.normal_mapped() && sphere.material_mapped() && sphere.material.blend.is_none());
    assert_eq!(pane.material.blend, Some(0.4));
    s.size = (64, 64);
    let mut r = renderer();
    let plan = r.plan(&s, ashade::PrepareOptions::default()).unwrap();
    assert!(
        plan.pipelines.iter().any(|p| p.normal_mapped && p.material_mapped),
        "{plan}"
    );
    r.render(&s).unwrap();
    assert_clean(r);
}
