//! Back-face culling changes no pixel: for every closed mesh (the procedural solids, and the
//! closed meshes in assets/), culled and unculled renders are byte-identical in every mode, a
//! mirrored or inside-out mesh culls the right side, and an open mesh, or an eye inside a
//! closed one, is still drawn two-sided.

mod common;

use std::path::Path;
use std::sync::Arc;

use ashade::mesh::{self, Closure};
use ashade::shading::Preset;
use ashade::{Cull, Frame, Renderer, Scene};
use common::{assert_clean, differing_pixels, lit_pixels, renderer};
use glam::{DMat4, DVec3};

fn asset(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models").join(p)
}

/// Renders `scene` with every face drawn (its objects double-sided) and with the default
/// choice; returns both frames and what the default culled.
fn both(r: &mut Renderer, scene: &Scene) -> (Frame, Frame, Cull) {
    let mut two_sided = scene.clone();
    two_sided.objects.iter_mut().for_each(|o| o.double_sided = Some(true));
    let off = r.prepare(&two_sided).unwrap();
    let on = r.prepare(scene).unwrap();
    let cull = on.culling()[0].cull;
    (r.draw(&off).unwrap(), r.draw(&on).unwrap(), cull)
}

/// The closed scenes: procedural solids seen from an angle, and the closed asset meshes.
fn closed_scenes() -> Vec<(String, Scene)> {
    let mut sphere = Scene::lecture_sphere(24).unwrap();
    sphere.size = (160, 160);
    let mut torus = sphere.clone();
    torus.objects[0].mesh = Arc::new(mesh::torus(16).unwrap());
    torus.camera.eye = DVec3::new(0.0, 1.6, 2.6);
    let mut cube = sphere.clone();
    cube.objects[0].mesh = Arc::new(mesh::cube());
    cube.camera.eye = DVec3::new(3.0, 2.5, 4.0);
    let mut out = vec![
        ("sphere".to_string(), sphere),
        ("torus".into(), torus),
        ("cube".into(), cube),
    ];
    for p in ["spot/spot.obj", "fandisk.obj"] {
        let mut s = Scene::from_obj(&asset(p)).unwrap();
        s.size = (160, 160);
        out.push((p.to_string(), s));
    }
    out
}

#[test]
fn the_real_meshes_close_as_the_design_notes_say() {
    let closure = |p: &str| mesh::closure(&mesh::load_obj(&asset(p), &Default::default()).unwrap().mesh);
    assert_eq!(closure("spot/spot.obj"), Closure::Closed { outward: true });
    assert_eq!(closure("fandisk.obj"), Closure::Closed { outward: true });
    for open in ["stanford-bunny.obj", "teapot.obj", "suzanne.obj"] {
        assert!(!closure(open).is_closed(), "{open}: {}", closure(open));
    }
}

#[test]
fn culling_closed_meshes_changes_no_pixel_in_any_mode() {
    let mut r = renderer();
    for (name, scene) in closed_scenes() {
        for mode in Preset::ALL {
            if mode == Preset::Textured && scene.objects[0].mesh.texcoords.is_none() {
                continue; // fandisk has no texture coordinates: textured does not apply
            }
            let mut s = scene.clone();
            s.set_preset(mode);
            let (off, on, cull) = both(&mut r, &s);
            assert_eq!(
                cull,
                Cull::Back,
                "{name} {mode}: a closed mesh seen from outside is culled"
            );
            assert!(lit_pixels(&on) > 500, "{name} {mode}: the mesh is in view");
            assert_eq!(differing_pixels(&off, &on), 0, "{name} {mode}: culling changed pixels");
        }
    }
    assert_clean(r);
}

#[test]
fn a_mirrored_or_inside_out_mesh_culls_the_other_side() {
    let mut r = renderer();
    for (name, scene) in closed_scenes() {
        let mut mirrored = scene.clone();
        mirrored.set_preset(Preset::BlinnPhong);
        mirrored.objects[0].transform = DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0)) * mirrored.objects[0].transform;
        let (off, on, cull) = both(&mut r, &mirrored);
        assert_eq!(cull, Cull::Front, "{name}: a mirror swaps the winding on screen");
        assert!(lit_pixels(&on) > 500);
        assert_eq!(
            differing_pixels(&off, &on),
            0,
            "{name} mirrored: culling changed pixels"
        );

        // Every triangle wound the other way round: the whole mesh is inside out.
        let mut flipped = scene.clone();
        flipped.set_preset(Preset::Flat);
        let mut m = (*flipped.objects[0].mesh).clone();
        for t in m.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        flipped.objects[0].mesh = Arc::new(m);
        let (off, on, cull) = both(&mut r, &flipped);
        assert_eq!(cull, Cull::Front, "{name}: inside out");
        assert_eq!(
            differing_pixels(&off, &on),
            0,
            "{name} inside out: culling changed pixels"
        );
    }
    assert_clean(r);
}

#[test]
fn open_meshes_and_an_eye_inside_stay_two_sided() {
    let mut r = renderer();
    // The plane faces +Y; seen from below, only its back face is in view.
    let mut below = Scene::lecture_sphere(8).unwrap();
    below.size = (96, 96);
    below.objects[0].mesh = Arc::new(mesh::plane());
    below.camera.eye = DVec3::new(0.0, -3.0, 0.5);
    below.lights = vec![ashade::scene::Light::Directional {
        direction: DVec3::NEG_Y,
        color: [0.8; 3],
    }];
    let (off, on, cull) = both(&mut r, &below);
    assert_eq!(cull, Cull::None);
    assert!(lit_pixels(&on) > 1000, "the plane's back face is drawn");
    assert_eq!(differing_pixels(&off, &on), 0);

    // The teapot is open (its lid): its inside shows through the gap, and it is not culled.
    let mut teapot = Scene::from_obj(&asset("teapot.obj")).unwrap();
    teapot.size = (96, 96);
    let (off, on, cull) = both(&mut r, &teapot);
    assert_eq!(cull, Cull::None);
    assert_eq!(differing_pixels(&off, &on), 0);

    // The eye inside the sphere sees its inner (back) faces.
    let mut inside = Scene::lecture_sphere(16).unwrap();
    inside.size = (96, 96);
    inside.camera.eye = DVec3::new(0.0, 0.0, 0.3);
    let (off, on, cull) = both(&mut r, &inside);
    assert_eq!(cull, Cull::None);
    assert!(lit_pixels(&on) > 9000, "the inside of the sphere fills the view");
    assert_eq!(differing_pixels(&off, &on), 0);

    // `double_sided = false` forces culling even where it is visible: the sphere from inside
    // then shows nothing. (The scene key, so a test that it is honoured.)
    inside.objects[0].double_sided = Some(false);
    let (_, on, cull) = both(&mut r, &inside);
    assert_eq!(cull, Cull::Back);
    assert_eq!(lit_pixels(&on), 0);
    assert_clean(r);
}

#[test]
fn a_sequence_switches_pipelines_when_the_camera_enters_the_mesh() {
    let mut r = renderer();
    let mut s = Scene::lecture_sphere(16).unwrap();
    s.size = (64, 64);
    let mut p = r.prepare(&s).unwrap();
    assert_eq!(p.culling()[0].cull, Cull::Back);
    s.camera.eye = DVec3::new(0.0, 0.0, 0.3);
    r.update(&mut p, &s).unwrap();
    assert_eq!(p.culling()[0].cull, Cull::None);
    let f = r.draw(&p).unwrap();
    assert_eq!(lit_pixels(&f), 64 * 64, "from inside, the sphere fills the view");
    drop(p);
    assert_clean(r);
}

#[test]
fn the_scene_key_double_sided_reaches_the_object_and_the_plan() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.toml");
    let scene_with = |key: &str| {
        std::fs::write(
            &path,
            format!("[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n[[object]]\nmesh = \"sphere\"\n{key}\n"),
        )
        .unwrap();
        Scene::load(&path)
    };
    assert_eq!(scene_with("").unwrap().objects[0].double_sided, None);
    let forced = scene_with("double_sided = true").unwrap();
    assert_eq!(forced.objects[0].double_sided, Some(true));
    let mut r = common::renderer();
    let plan = r.plan(&forced, Default::default()).unwrap().to_string();
    assert!(plan.contains("both sides drawn (double_sided = true)"), "{plan}");
    let auto = r
        .plan(&scene_with("").unwrap(), Default::default())
        .unwrap()
        .to_string();
    assert!(
        auto.contains("back faces culled (closed, wound outward, by construction)"),
        "{auto}"
    );
    let err = scene_with("double_sided = \"yes\"").unwrap_err().to_string();
    assert!(err.contains("line 6"), "{err}");
}

/// The near-plane rule on both sides of where the near plane starts to cut a closed mesh. A
/// cube's corner is put δ inside the near-plane rectangle's corner, then δ beyond the near
/// plane: the first shows the cube's inner faces through the cut (culling them would leave a
/// hole, which `double_sided = false` shows), the second cuts nothing and is culled. A reach
/// that left out the rectangle's half-extents, or its margin, would cull the first. The eye
/// just inside and just outside a face tests the eye's own reach likewise.
#[test]
fn culling_is_right_on_both_sides_of_the_near_plane_and_eye_reach() {
    let mut r = renderer();
    let mut s = Scene::lecture_sphere(8).unwrap();
    s.size = (96, 96);
    s.set_preset(Preset::Flat);
    s.objects[0].mesh = Arc::new(mesh::cube());
    s.camera.eye = DVec3::ZERO;
    s.camera.target = DVec3::NEG_Z;
    s.camera.near = 0.5;
    s.camera.far = 100.0;
    let (hw, hh) = s.camera.half_extents_at(s.camera.near, 1.0);
    let delta = 0.2 * hw;
    // The cube's (-1, -1, +1) corner at the near rectangle's top-right corner, moved by
    // (-δ, -δ, `along`).
    let place = |s: &mut Scene, along: f64| {
        let corner = DVec3::new(hw - delta, hh - delta, -s.camera.near + along);
        s.objects[0].transform = DMat4::from_translation(corner + DVec3::new(1.0, 1.0, -1.0));
    };
    let culled_by_force = |r: &mut Renderer, s: &Scene| {
        let mut forced = s.clone();
        forced.objects[0].double_sided = Some(false);
        let p = r.prepare(&forced).unwrap();
        r.draw(&p).unwrap()
    };

    place(&mut s, delta);
    let (off, on, cull) = both(&mut r, &s);
    assert_eq!(cull, Cull::None, "the near plane cuts the cube");
    assert_eq!(differing_pixels(&off, &on), 0);
    let hole = differing_pixels(&off, &culled_by_force(&mut r, &s));
    assert!(hole > 20, "the cut shows the inner faces ({hole} pixels would be lost)");

    place(&mut s, -delta);
    let (off, on, cull) = both(&mut r, &s);
    assert_eq!(cull, Cull::Back, "nothing is cut δ beyond the near plane");
    assert!(lit_pixels(&on) > 500, "the cube is in view");
    assert_eq!(differing_pixels(&off, &on), 0);

    // The eye a hair inside the cube's +Z face, then a hair outside it (the near plane
    // nearer still), looking at the cube.
    s.objects[0].transform = DMat4::IDENTITY;
    s.camera.near = 1e-3;
    for (z, want) in [(1.0 - 1e-2, Cull::None), (1.0 + 1e-2, Cull::Back)] {
        s.camera.eye = DVec3::new(0.1, 0.2, z);
        s.camera.target = DVec3::new(0.1, 0.2, -1.0);
        let (off, on, cull) = both(&mut r, &s);
        assert_eq!(cull, want, "eye at z = {z}");
        assert_eq!(differing_pixels(&off, &on), 0, "eye at z = {z}");
        if want == Cull::None {
            let lost = differing_pixels(&off, &culled_by_force(&mut r, &s));
            assert!(lost > 1000, "from inside only the inner faces show ({lost} pixels)");
        }
    }
    assert_clean(r);
}
