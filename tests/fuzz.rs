//! Property-based fuzzing of the loaders: OBJ, MTL, scene and glTF files assembled from their
//! own grammar with hostile values (zero, negative, huge and wrapping indices; NaN, Inf and 1e39
//! coordinates; missing fields; paths out of the folder; garbage lines). Whatever comes in,
//! the loader returns a value or an error — it never panics — and a scene it accepts passes
//! validation. Bounded by case count (a few seconds in `make test`); any failure proptest
//! finds is kept by proptest under proptest-regressions/ (committed) and replayed first on
//! every run.

use std::path::PathBuf;

use ashade::Scene;
use proptest::prelude::*;

fn scratch(tag: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz").join(tag);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        (-10.0f64..10.0).prop_map(|x| format!("{x}")),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e39".to_string()),
        Just("-0".to_string()),
        Just("1e-45".to_string()),
        Just("x".to_string()),
        Just(String::new()),
    ]
}

fn index() -> impl Strategy<Value = String> {
    prop_oneof![
        (1i64..12).prop_map(|i| i.to_string()),
        (-12i64..0).prop_map(|i| i.to_string()),
        Just("0".to_string()),
        Just("-6148914691236517207".to_string()),
        Just("9223372036854775807".to_string()),
        Just("99999999999999999999".to_string()),
        Just("-100".to_string()),
        Just(String::new()),
    ]
}

fn corner() -> impl Strategy<Value = String> {
    (index(), proptest::option::of(index()), proptest::option::of(index())).prop_map(|(v, t, n)| match (t, n) {
        (None, None) => v,
        (Some(t), None) => format!("{v}/{t}"),
        (None, Some(n)) => format!("{v}//{n}"),
        (Some(t), Some(n)) => format!("{v}/{t}/{n}"),
    })
}

fn obj_line() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (number(), number(), number()).prop_map(|(a, b, c)| format!("v {a} {b} {c}")),
        1 => (number(), number()).prop_map(|(a, b)| format!("vt {a} {b}")),
        1 => (number(), number(), number()).prop_map(|(a, b, c)| format!("vn {a} {b} {c}")),
        4 => proptest::collection::vec(corner(), 0..6).prop_map(|c| format!("f {}", c.join(" "))),
        1 => Just("mtllib m.mtl".to_string()),
        1 => Just("mtllib /etc/passwd".to_string()),
        1 => Just("usemtl m".to_string()),
        1 => Just("o thing".to_string()),
        1 => "[ -~]{0,20}".prop_map(|s| s),
    ]
}

fn mtl_text() -> impl Strategy<Value = String> {
    (
        number(),
        number(),
        proptest::option::of(prop_oneof![Just("missing.png"), Just("../../x.png"), Just("m.obj")]),
    )
        .prop_map(|(kd, ns, map)| {
            let mut s = format!("newmtl m\nKd {kd} {kd} {kd}\nNs {ns}\n");
            if let Some(m) = map {
                s += &format!("map_Kd {m}\n");
            }
            s
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn obj_and_mtl_never_panic(lines in proptest::collection::vec(obj_line(), 0..24), mtl in mtl_text()) {
        let dir = scratch("obj");
        std::fs::write(dir.join("m.mtl"), &mtl).unwrap();
        let path = dir.join("m.obj");
        std::fs::write(&path, lines.join("\n")).unwrap();
        let loaded = std::panic::catch_unwind(|| Scene::from_obj(&path));
        prop_assert!(loaded.is_ok(), "panicked on:\n{}\n--- mtl:\n{mtl}", lines.join("\n"));
        if let Ok(Ok(scene)) = loaded {
            prop_assert!(scene.validate().is_ok());
            prop_assert!(scene.objects[0].mesh.positions.iter().flatten().all(|c| c.is_finite()));
        }
    }

    #[test]
    fn scene_files_never_panic(
        size in prop_oneof![Just("[512, 512]"), Just("[0, 5]"), Just("[-1, 4]"), Just("[70000, 2]"), Just("\"big\"")],
        fov in number(),
        eye in (number(), number(), number()),
        mesh in prop_oneof![Just("sphere"), Just("torus"), Just("cube"), Just("plane"), Just("nope"), Just("../x.obj"), Just("m.obj")],
        stacks in prop_oneof![Just("2"), Just("0"), Just("1"), Just("8193"), Just("-3"), Just("\"x\"")],
        mode in prop_oneof![Just("flat"), Just("gooch"), Just("textured"), Just("shiny")],
        lights in 0usize..10,
        extra in prop_oneof![Just(""), Just("bogus = 1\n"), Just("[output]\nsamples = 3\n")],
    ) {
        let dir = scratch("scene");
        let mut text = format!(
            "{extra}[output]\nsize = {size}\n[camera]\neye = [{}, {}, {}]\ntarget = [0, 0, 0]\nfov_y = {fov}\n",
            eye.0, eye.1, eye.2
        );
        for k in 0..lights {
            text += &format!("[[light]]\ntype = \"directional\"\ndirection = [{k}, 1, 0]\n");
        }
        text += &format!("[[object]]\nmesh = \"{mesh}\"\nstacks = {stacks}\nmode = \"{mode}\"\n");
        let path = dir.join("s.toml");
        std::fs::write(&path, &text).unwrap();
        let loaded = std::panic::catch_unwind(|| Scene::load(&path));
        prop_assert!(loaded.is_ok(), "panicked on:\n{text}");
        match loaded {
            Ok(Ok(scene)) => prop_assert!(scene.validate().is_ok(), "accepted but invalid:\n{text}"),
            Ok(Err(e)) => prop_assert_eq!(e.to_string().lines().count(), 1, "not one line: {}", e),
            Err(_) => {}
        }
    }

    #[test]
    fn gltf_files_never_panic(
        edits in proptest::collection::vec((0usize..GLTF_FIELDS.len(), gltf_value()), 0..6),
        cut in proptest::option::of(0usize..600),
    ) {
        let dir = scratch("gltf");
        let mut doc = gltf_document();
        for (field, value) in &edits {
            if let Some(slot) = doc.pointer_mut(GLTF_FIELDS[*field]) {
                *slot = value.clone();
            }
        }
        let mut bytes = serde_json::to_vec(&doc).unwrap();
        if let Some(n) = cut {
            bytes.truncate(n);
        }
        let path = dir.join("f.gltf");
        std::fs::write(&path, &bytes).unwrap();
        let loaded = std::panic::catch_unwind(|| Scene::from_gltf(&path));
        prop_assert!(loaded.is_ok(), "panicked on:\n{}", String::from_utf8_lossy(&bytes));
        match loaded {
            Ok(Ok(scene)) => prop_assert!(scene.validate().is_ok(), "accepted but invalid"),
            Ok(Err(e)) => prop_assert_eq!(e.to_string().lines().count(), 1, "not one line: {}", e),
            Err(_) => {}
        }
    }
}

/// The fields the glTF fuzzer overwrites (JSON pointers into [`gltf_document`]).
const GLTF_FIELDS: [&str; 16] = [
    "/accessors/0/count",
    "/accessors/0/byteOffset",
    "/accessors/0/componentType",
    "/accessors/0/type",
    "/accessors/1/count",
    "/accessors/1/componentType",
    "/bufferViews/0/byteOffset",
    "/bufferViews/0/byteLength",
    "/bufferViews/0/byteStride",
    "/bufferViews/1/buffer",
    "/buffers/0/byteLength",
    "/buffers/0/uri",
    "/meshes/0/primitives/0/indices",
    "/meshes/0/primitives/0/mode",
    "/nodes/0/children",
    "/nodes/0/matrix",
];

fn gltf_value() -> impl Strategy<Value = serde_json::Value> {
    use serde_json::json;
    prop_oneof![
        (-3i64..40).prop_map(|i| json!(i)),
        Just(json!(u32::MAX)),
        Just(json!(i64::MAX)),
        Just(json!(-1)),
        Just(json!(1e300)),
        Just(json!(5120)),
        Just(json!(5126)),
        Just(json!(5125)),
        Just(json!("VEC2")),
        Just(json!("MAT4")),
        Just(json!("data:application/octet-stream;base64,AAAA")),
        Just(json!("data:,raw")),
        Just(json!("../../etc/passwd")),
        Just(json!([0])),
        Just(json!([0, 0])),
        Just(json!([1e308, 0, 0, 0, 0, 1e308, 0, 0, 0, 0, 1e308, 0, 0, 0, 0, 1])),
        Just(json!(null)),
        Just(json!({})),
    ]
}

/// A valid glTF of one triangle (float positions, u16 indices) in a data-URI buffer.
fn gltf_document() -> serde_json::Value {
    use base64::Engine as _;
    let mut bin: Vec<u8> = [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    bin.extend([0u16, 1, 2, 0].iter().flat_map(|i| i.to_le_bytes()));
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    serde_json::json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": bin.len(), "uri": uri}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "type": "VEC3", "count": 3, "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "type": "SCALAR", "count": 3}
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}]
    })
}
