//! Scene files and the render plan: a multi-object, multi-mode, two-light scene matches the
//! reference; the plan builds only what a scene needs and agrees with what preparing it
//! creates; bad scene files give one line with the line and column.

mod common;

use std::path::Path;

use ashade::reference::rasterize;
use ashade::Scene;
use common::{assert_clean, assert_matches_allowing, renderer};

fn asset(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(rel)
}

#[test]
fn the_showcase_renders_in_one_pass_and_matches_the_reference() {
    let mut scene = Scene::load(&asset("showcase.toml")).unwrap();
    assert_eq!((scene.objects.len(), scene.lights.len()), (6, 2));
    scene.size = (480, 320);
    let mut r = renderer();
    let frame = r.render(&scene).unwrap();
    // Up to 4 of 153,600 pixels may fail: where a flat facet meets the background in a sliver
    // thinner than the rounding between f32 and f64, the reference can cover a pixel centre
    // with a facet whose colour appears nowhere within 1 px of the GPU's image (seen: 2).
    assert_matches_allowing(
        "showcase",
        &frame.to_rgb8(),
        &rasterize(&scene).to_rgb8(),
        4,
        1,
        0.01,
        4,
    );
    assert_clean(r);
}

#[test]
fn a_matte_scene_plans_one_pipeline_and_position_normal_vertices() {
    let scene = Scene::load(&asset("scenes/matte.toml")).unwrap();
    let mut r = renderer();
    let plan = r.plan(&scene, Default::default()).unwrap();
    assert_eq!(plan.pipelines.len(), 1, "{plan}");
    assert_eq!(plan.pipelines[0].attributes, ["position", "normal"]);
    assert_eq!(plan.pipelines[0].bytes_per_vertex, 24);
    assert!(!plan.pipelines[0].textured);
    assert_eq!(plan.descriptor_sets_per_slot, 1);
    let prepared = r.prepare(&scene).unwrap();
    assert_eq!(r.pipelines_created(), 1);
    assert_eq!(prepared.uploaded_bytes(), plan.upload_bytes(), "{plan}");
    drop(prepared);
    assert_clean(r);
}

#[test]
fn the_full_scene_plans_every_mode_it_uses_and_nothing_more() {
    let scene = Scene::load(&asset("showcase.toml")).unwrap();
    let mut r = renderer();
    let plan = r.plan(&scene, Default::default()).unwrap();
    let names: Vec<&str> = plan.pipelines.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "face × lambert, 2 lights, back faces culled, attenuated lights",
            "vertex × lambert, 2 lights, back faces culled, attenuated lights",
            "pixel × phong, 2 lights, back faces culled, attenuated lights",
            "pixel × blinn-phong, 2 lights, back faces culled, attenuated lights",
            "pixel × lecture × texture, 2 lights, back faces culled, attenuated lights",
            "pixel × gooch, 2 lights, back faces culled, attenuated lights",
            "silhouette edges",
        ]
    );
    // Texture coordinates only where textured; face data only where flat.
    for p in &plan.pipelines {
        assert_eq!(
            p.attributes.contains(&"texcoord"),
            p.textured || p.normal_mapped,
            "{}",
            p.name
        );
        assert_eq!(
            p.attributes.contains(&"face centroid"),
            p.name.starts_with("face"),
            "{}",
            p.name
        );
    }
    // The two 12-stack spheres and the two 48-stack spheres share their meshes: each mesh is
    // uploaded once per layout it is drawn with; edges only for the object with silhouettes.
    let uploads: Vec<&str> = plan.uploads.iter().map(|u| u.what.as_str()).collect();
    assert_eq!(
        uploads
            .iter()
            .filter(|u| u.starts_with("sphere(48 stacks): 4751 vertices"))
            .count(),
        1,
        "{plan}"
    );
    assert_eq!(uploads.iter().filter(|u| u.contains("edges")).count(), 1, "{plan}");
    assert_eq!(uploads.iter().filter(|u| u.starts_with("texture")).count(), 1, "{plan}");
    let prepared = r.prepare(&scene).unwrap();
    assert_eq!(r.pipelines_created(), plan.pipelines.len());
    assert_eq!(prepared.uploaded_bytes(), plan.upload_bytes(), "{plan}");
    // Preparing again creates no pipeline.
    r.prepare(&scene).unwrap();
    assert_eq!(r.pipelines_created(), plan.pipelines.len());
    drop(prepared);
    assert_clean(r);
}

/// A mesh with vertex colours has a vertex format, and so a pipeline, of its own: beside the
/// same mode without them the plan lists both, as preparing creates both.
#[test]
fn vertex_colours_plan_a_pipeline_of_their_own() {
    let mut scene = Scene::lecture_sphere(8).unwrap();
    let mut coloured = scene.objects[0].clone();
    let mut mesh = (*coloured.mesh).clone();
    mesh.colors = Some(vec![[0.5, 1.0, 0.25]; mesh.positions.len()]);
    coloured.mesh = std::sync::Arc::new(mesh);
    scene.objects.push(coloured);
    let mut r = renderer();
    let plan = r.plan(&scene, Default::default()).unwrap();
    let names: Vec<&str> = plan.pipelines.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "face × lambert, 1 light, back faces culled",
            "face × lambert × vertex colour, 1 light, back faces culled"
        ]
    );
    assert!(plan.pipelines[1].attributes.contains(&"face colour"), "{plan}");
    let prepared = r.prepare(&scene).unwrap();
    assert_eq!(r.pipelines_created(), plan.pipelines.len());
    assert_eq!(prepared.uploaded_bytes(), plan.upload_bytes(), "{plan}");
    drop(prepared);
    assert_clean(r);
}

#[test]
fn bad_scene_files_give_one_line_with_line_and_column() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad-scenes");
    std::fs::create_dir_all(&dir).unwrap();
    let head = "[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n";
    let cases = [
        (
            "unknown key",
            format!("{head}[[object]]\nmesh = \"sphere\"\ncolour = 1\n"),
            "line 6, column 1",
        ),
        (
            "wrong type",
            format!("{head}[[object]]\nmesh = \"sphere\"\nstacks = \"many\"\n"),
            "line 6, column 10",
        ),
        (
            "missing mesh",
            format!("{head}[[object]]\nmesh = \"nowhere.obj\"\n"),
            "line 5, column 8",
        ),
        (
            "unknown mesh",
            format!("{head}[[object]]\nmesh = \"teapot\"\n"),
            "line 5, column 8",
        ),
        (
            "negative size",
            format!("[output]\nsize = [-5, 10]\n{head}[[object]]\nmesh = \"sphere\"\n"),
            "line 2, column",
        ),
        (
            "zero size",
            format!("[output]\nsize = [0, 10]\n{head}[[object]]\nmesh = \"sphere\"\n"),
            "line 2, column 8",
        ),
        (
            "bad mode",
            format!("{head}[[object]]\nmesh = \"sphere\"\nmode = \"shiny\"\n"),
            "line 6, column 8",
        ),
        (
            "stacks on a cube",
            format!("{head}[[object]]\nmesh = \"cube\"\nstacks = 4\n"),
            "line 6, column 10",
        ),
        (
            "silly tessellation",
            format!("{head}[[object]]\nmesh = \"sphere\"\nstacks = 1\n"),
            "line 6, column 10",
        ),
    ];
    for (what, text, located) in cases {
        let p = dir.join(format!("{}.toml", what.replace(' ', "-")));
        std::fs::write(&p, text).unwrap();
        let e = Scene::load(&p)
            .err()
            .unwrap_or_else(|| panic!("{what}: accepted"))
            .to_string();
        assert_eq!(e.lines().count(), 1, "{what}: {e}");
        assert!(
            e.contains(located) && e.contains(&p.display().to_string()),
            "{what}: {e}"
        );
    }
}

/// Framing (the camera an OBJ or glTF without a camera gets) on both sides of its depth
/// range: two small squares at the two ends of the scene's bounds along the view axis, the
/// nearest and the farthest thing the near and far planes must keep. Framed, the image equals
/// the one with the near plane a hundred times nearer and the far plane at infinity. Planes
/// at 0.85 of the bounding sphere's radius from its centre, instead of 1.5, cut a square.
#[test]
fn framing_keeps_the_nearest_and_farthest_vertex_of_the_bounds() {
    use glam::{DMat4, DVec3};
    let mut s = Scene::lecture_sphere(8).unwrap();
    s.size = (128, 128);
    // Two small squares facing the eye, at the two ends of the bounds along the view axis.
    let mut far_square = s.objects[0].clone();
    far_square.mesh = std::sync::Arc::new(ashade::mesh::plane());
    far_square.source = ashade::scene::MeshSource::Plane;
    let mut near_square = far_square.clone();
    let small = DMat4::from_rotation_x(std::f64::consts::FRAC_PI_2) * DMat4::from_scale(DVec3::splat(0.05));
    near_square.transform = DMat4::from_translation(DVec3::new(-0.5, 0.0, 1.0)) * small;
    far_square.transform = DMat4::from_translation(DVec3::new(0.5, 0.0, -1.0)) * small;
    s.objects = vec![near_square, far_square];
    s.frame_all();
    let mut r = renderer();
    let framed = r.render(&s).unwrap();
    let mut open = s.clone();
    open.camera.near /= 100.0;
    open.camera.far = f64::INFINITY;
    let unclipped = r.render(&open).unwrap();
    assert!(common::lit_pixels(&unclipped) > 40, "both squares are in view");
    assert_eq!(
        common::differing_pixels(&framed, &unclipped),
        0,
        "framing clipped a square"
    );
    assert_clean(r);
}
