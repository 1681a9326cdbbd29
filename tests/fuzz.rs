//! Property-based fuzzing of the loaders: OBJ, MTL and scene files assembled from their own
//! grammar with hostile values (zero, negative, huge and wrapping indices; NaN, Inf and 1e39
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
}
