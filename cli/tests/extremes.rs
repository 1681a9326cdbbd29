//! Every case of shared/extremes.md, named after its number, with the behaviour that is
//! right. Renders go to a 32-bit float attachment with the final clamp off
//! (`OutputFormat::Float`), so any NaN or Inf the shading makes is seen, and each one is
//! checked for it; where a reference exists the image is compared with it.

#[path = "../../tests/common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ashade::mesh::{self, Mesh};
use ashade::reference::rasterize;
use ashade::scene::{Light, MeshSource, Object, OutputFormat, Texture};
use ashade::shading::{Interpolation, Model, Preset, Shading};
use ashade::{Frame, Renderer, Scene};
use common::{assert_clean, assert_matches, assert_matches_reference, png_header, renderer};
use glam::{DMat4, DVec3};

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("extremes").join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const TRI: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n";

fn obj_error(name: &str, text: &str) -> String {
    let d = dir(name);
    let p = write(&d, "m.obj", text);
    let e = Scene::from_obj(&p).err().unwrap_or_else(|| panic!("{name}: accepted"));
    let s = e.to_string();
    assert!(s.contains("m.obj"), "{name}: the error names the file: {s}");
    assert!(e.is_input(), "{name}: an input error");
    s
}

/// Renders `scene` to the float attachment and checks every value is finite.
fn render_finite(r: &mut Renderer, scene: &Scene) -> Frame {
    let mut s = scene.clone();
    s.output = OutputFormat::Float;
    let f = r.render(&s).unwrap();
    let raw = f.float.as_ref().expect("float readback");
    let bad = raw.iter().position(|p| p.iter().any(|v| !v.is_finite()));
    assert!(
        bad.is_none(),
        "non-finite value at pixel {bad:?}: {:?}",
        bad.map(|i| raw[i])
    );
    f
}

fn plane_scene(shading: Shading, light: Light) -> Scene {
    let mut s = Scene::lecture_sphere(4).unwrap();
    s.size = (64, 64);
    s.camera.eye = DVec3::new(0.0, 2.0, 2.0);
    let o = &mut s.objects[0];
    o.source = MeshSource::Plane;
    o.mesh = Arc::new(mesh::plane());
    o.shading = shading;
    s.set_light(light);
    s
}

fn shading(interpolation: Interpolation, model: Model) -> Shading {
    Shading {
        interpolation,
        model,
        textured: false,
    }
}

/// Every covered pixel of a float frame, by the reference's coverage.
fn covered_values(scene: &Scene, f: &Frame) -> Vec<[f32; 4]> {
    let cov = rasterize(scene).covered;
    f.float
        .as_ref()
        .unwrap()
        .iter()
        .zip(cov)
        .filter(|(_, c)| *c)
        .map(|(v, _)| *v)
        .collect()
}

#[test]
fn case_01_face_index_zero_names_file_and_line() {
    let e = obj_error("c01", &format!("{TRI}f 0 1 2\n"));
    assert!(e.contains(":6:") && e.contains("1-based"), "{e}");
}

#[test]
fn case_02_index_past_the_end_or_huge_negative() {
    assert!(obj_error("c02a", &format!("{TRI}f 1 2 4\n")).contains(":6:"));
    assert!(obj_error("c02b", &format!("{TRI}f -9223372036854775807 1 2\n")).contains(":6:"));
    assert!(obj_error("c02c", &format!("{TRI}f 99999999999999999999999 1 2\n")).contains(":6:"));
}

#[test]
fn case_03_relative_texcoord_and_normal_indices_never_panic() {
    // The test profile has overflow checks on, where tobj 4.0.5 panics on these.
    assert!(obj_error("c03a", &format!("{TRI}f 1/-100 2/1 3/1\n")).contains(":6:"));
    assert!(obj_error("c03b", &format!("{TRI}f 1//-100 2//1 3//1\n")).contains(":6:"));
}

#[test]
fn case_04_wrapping_normal_index_is_rejected() {
    assert!(obj_error("c04", &format!("{TRI}f 1//-6148914691236517207 2//1 3//1\n")).contains(":6:"));
}

#[test]
fn case_05_non_finite_or_huge_vertices_are_rejected_naming_the_line() {
    for (k, v) in ["v nan 0 0", "v inf 0 0", "v 1e39 0 0"].iter().enumerate() {
        let e = obj_error(&format!("c05{k}"), &format!("{v}\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
        assert!(e.contains(":1:"), "{v}: {e}");
    }
}

#[test]
fn case_06_zero_vn_is_replaced_by_the_face_normal() {
    let d = dir("c06");
    let p = write(
        &d,
        "m.obj",
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n",
    );
    let mut scene = Scene::from_obj(&p).unwrap();
    assert_eq!(scene.objects[0].mesh.normals[0], [0.0, 0.0, 1.0]);
    scene.size = (48, 48);
    scene.set_preset(Preset::Phong);
    let mut r = renderer();
    render_finite(&mut r, &scene);
    assert_clean(r);
}

#[test]
fn case_07_empty_obj_or_no_faces_is_nothing_to_render() {
    assert!(obj_error("c07a", "").contains("nothing to render"));
    assert!(obj_error("c07b", "v 0 0 0\nv 1 0 0\n").contains("nothing to render"));
}

#[test]
fn case_08_degenerate_triangles_make_no_nan_and_no_silhouette() {
    let clean = mesh::uv_sphere(16).unwrap();
    let mut dirty = clean.clone();
    // In front of the sphere, where any area would show: three distinct vertices exactly on
    // one line (y = 0, z = 1.05), two distinct vertices at one bit-identical point with a
    // third, and a repeated index.
    let base = dirty.positions.len() as u32;
    let points = [
        [-0.2, 0.0, 1.05],
        [0.0, 0.0, 1.05],
        [0.2, 0.0, 1.05],
        [0.1, 0.1, 1.05],
        [0.1, 0.1, 1.05],
        [0.3, -0.1, 1.05],
    ];
    for p in points {
        dirty.positions.push(p);
        dirty.normals.push([0.0, 0.0, 1.0]);
        if let Some(t) = dirty.texcoords.as_mut() {
            t.push([0.5, 0.5]);
        }
    }
    let [a, b, c, d, e, f] = std::array::from_fn(|k| base + k as u32);
    dirty.indices.extend_from_slice(&[a, c, b, d, e, f, 40, 40, 41]);
    // Each once, so that their edges would be open boundaries, always drawn as silhouettes,
    // were they not left out.
    for t in dirty.triangle_count() - 3..dirty.triangle_count() {
        assert!(dirty.face_normal(t).is_none(), "triangle {t} is truly degenerate");
    }
    let mut r = renderer();
    for preset in Preset::ALL {
        let mut a = Scene::lecture_sphere(16).unwrap();
        a.size = (96, 96);
        a.set_preset(preset);
        a.set_silhouettes(Some(Default::default()));
        let mut b = a.clone();
        b.objects[0].mesh = Arc::new(dirty.clone());
        let fa = render_finite(&mut r, &a);
        let fb = render_finite(&mut r, &b);
        let changed = common::differing_pixels(&fa, &fb);
        assert_eq!(changed, 0, "{preset}: degenerate triangles changed {changed} pixels");
    }
    assert_clean(r);
}

#[test]
fn case_08_a_mesh_of_only_degenerate_triangles_renders_the_background_in_every_mode() {
    let mut m = mesh::uv_sphere(4).unwrap();
    // Collinear corners, a repeated index, two bit-identical points: no face has an area.
    m.positions = vec![[-0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 0.0, 0.0]];
    m.normals = vec![[0.0, 0.0, 1.0]; 3];
    m.texcoords = Some(vec![[0.5, 0.5]; 3]);
    m.indices = vec![0, 2, 1, 0, 0, 1];
    m.known_closure = None;
    assert!((0..m.triangle_count()).all(|t| m.face_normal(t).is_none()));
    let mut r = renderer();
    for preset in Preset::ALL {
        let mut s = Scene::lecture_sphere(4).unwrap();
        s.size = (32, 32);
        s.set_preset(preset);
        s.objects[0].mesh = Arc::new(m.clone());
        let f = render_finite(&mut r, &s);
        let background = f.rgba[..4].to_vec();
        assert!(
            f.rgba.chunks_exact(4).all(|p| p == background.as_slice()),
            "{preset}: a mesh without area drew something"
        );
    }
    assert_clean(r);
}

#[test]
fn case_09_missing_mtl_or_texture() {
    let d = dir("c09");
    // A missing MTL: default material, with a warning.
    let p = write(
        &d,
        "a.obj",
        &format!("mtllib missing.mtl\nusemtl x\n{TRI}f 1/1 2/1 3/1\n"),
    );
    let s = Scene::from_obj(&p).unwrap();
    assert!(
        s.warnings.iter().any(|w| w.contains("material library")),
        "{:?}",
        s.warnings
    );
    // A missing map_Kd: no texture, a warning; textured then falls back to the checker, warned.
    write(&d, "b.mtl", "newmtl m\nKd 0.5 0.5 0.5\nmap_Kd missing.png\n");
    let p = write(&d, "b.obj", &format!("mtllib b.mtl\nusemtl m\n{TRI}f 1/1 2/1 3/1\n"));
    let mut s = Scene::from_obj(&p).unwrap();
    assert!(
        s.warnings.iter().any(|w| w.contains("texture ignored")),
        "{:?}",
        s.warnings
    );
    s.set_preset(Preset::Textured);
    assert!(s.warnings.iter().any(|w| w.contains("checker")));
    // A texture the scene names explicitly: an error.
    let scene = write(
        &d,
        "s.toml",
        "[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n[[object]]\nmesh = \"sphere\"\nmode = \"textured\"\n[object.material]\ntexture = \"missing.png\"\n",
    );
    let e = Scene::load(&scene).unwrap_err().to_string();
    assert!(e.contains("missing.png"), "{e}");
}

#[test]
fn case_10_paths_escaping_the_folder_are_refused() {
    let d = dir("c10");
    let p = write(&d, "a.obj", &format!("mtllib /etc/passwd\n{TRI}f 1 2 3\n"));
    let e = Scene::from_obj(&p).unwrap_err().to_string();
    assert!(e.contains("outside") && e.contains("--allow-outside-paths"), "{e}");
    write(&d, "b.mtl", "newmtl m\nmap_Kd ../../x.png\n");
    let p = write(&d, "b.obj", &format!("mtllib b.mtl\nusemtl m\n{TRI}f 1/1 2/1 3/1\n"));
    assert!(Scene::from_obj(&p).unwrap_err().to_string().contains("outside"));
    let scene = write(
        &d,
        "s.toml",
        "[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n[[object]]\nmesh = \"../elsewhere.obj\"\n",
    );
    assert!(Scene::load(&scene).unwrap_err().to_string().contains("outside"));
    // Allowed on request: the OBJ then loads with the MTL simply missing.
    let p = d.join("a.obj");
    assert!(Scene::open(&p, true).is_ok());
}

/// Case 10, by symbolic link: a name that stays inside the folder but is a link to a file
/// outside it is refused like `../`; a link to a file inside is followed.
#[test]
fn case_10_a_symbolic_link_out_of_the_folder_is_refused() {
    use std::os::unix::fs::symlink;
    let d = dir("c10-link");
    let (inside, outside) = (d.join("scene"), d.join("private"));
    for f in [&inside, &outside] {
        std::fs::create_dir_all(f).unwrap();
    }
    write(&outside, "secret.mtl", "newmtl m\nKd 1 0 0\n");
    write(&inside, "real.mtl", "newmtl m\nKd 0 1 0\n");
    for (link, to) in [
        ("leak.mtl", outside.join("secret.mtl")),
        ("alias.mtl", inside.join("real.mtl")),
    ] {
        let l = inside.join(link);
        let _ = std::fs::remove_file(&l);
        symlink(to, &l).unwrap();
    }
    let obj = |name: &str, mtl: &str| write(&inside, name, &format!("mtllib {mtl}\nusemtl m\n{TRI}f 1 2 3\n"));
    let e = Scene::from_obj(&obj("leak.obj", "leak.mtl")).unwrap_err();
    let msg = e.to_string();
    assert!(e.is_input(), "{msg}");
    assert!(
        msg.contains("leak.mtl") && msg.contains("outside") && msg.contains("--allow-outside-paths"),
        "{msg}"
    );
    let s = Scene::from_obj(&obj("alias.obj", "alias.mtl")).unwrap();
    assert_eq!(
        s.objects[0].material.color,
        [0.0, 1.0, 0.0],
        "the link inside is followed"
    );
    // And from the command line: exit 2, the reason on one line, no image written.
    let out = inside.join("leak.png");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_ashade"))
        .arg("render")
        .arg(inside.join("leak.obj"))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("outside"), "{stderr}");
    assert!(!out.exists(), "no image for a refused scene");
}

#[test]
fn case_11_mtl_shininess_range() {
    let d = dir("c11");
    let mut r = renderer();
    for (k, ns) in ["0", "-5", "nan", "1e30"].iter().enumerate() {
        write(
            &d,
            &format!("m{k}.mtl"),
            &format!("newmtl m\nKd 0.8 0.3 0.2\nNs {ns}\n"),
        );
        let p = write(
            &d,
            &format!("m{k}.obj"),
            &format!("mtllib m{k}.mtl\nusemtl m\n{TRI}f 1 2 3\n"),
        );
        match Scene::from_obj(&p) {
            Ok(mut s) => {
                // [0, +inf) finite is the documented range.
                assert!(*ns == "0" || *ns == "1e30", "Ns {ns} accepted");
                s.size = (32, 32);
                s.set_preset(Preset::Phong);
                render_finite(&mut r, &s);
            }
            Err(e) => {
                assert!(*ns == "-5" || *ns == "nan", "Ns {ns} refused: {e}");
                assert!(
                    e.to_string().contains("shininess") && e.to_string().contains(&format!("m{k}.obj")),
                    "{e}"
                );
            }
        }
    }
    assert_clean(r);
}

#[test]
fn case_12_png_claiming_20000_squared_is_a_limit_error() {
    let d = dir("c12");
    let p = d.join("huge.png");
    std::fs::write(&p, png_header(20000, 20000)).unwrap();
    let t = std::time::Instant::now();
    let e = Texture::load(&p).unwrap_err().to_string();
    assert!(e.contains("huge.png") && e.to_lowercase().contains("limit"), "{e}");
    // Refused from the header: no 1.6 GB allocation was attempted.
    assert!(t.elapsed().as_secs() < 2);
}

#[test]
fn case_13_texture_above_max_image_dimension() {
    let mut r = renderer();
    let max = r.device().max_image_dimension();
    let mut s = Scene::lecture_sphere(4).unwrap();
    s.size = (16, 16);
    s.set_preset(Preset::Textured);
    let wide = Texture {
        name: "wide".into(),
        width: max + 1,
        height: 1,
        rgba: vec![255; (max as usize + 1) * 4],
        srgb: false,
        sampling: Default::default(),
    };
    s.objects[0].material.texture = Some(Arc::new(wide));
    let e = r.prepare(&s).err().expect("refused").to_string();
    assert!(e.contains("maxImageDimension2D"), "{e}");
    assert_clean(r);
}

#[test]
fn case_14_truncated_garbage_or_empty_texture_is_an_error() {
    let d = dir("c14");
    let good = std::fs::read(concat!(
        concat!(env!("CARGO_MANIFEST_DIR"), "/.."),
        "/assets/textures/checker.png"
    ))
    .unwrap();
    for (name, bytes) in [
        ("truncated.png", good[..good.len() / 2].to_vec()),
        ("garbage.png", b"not an image at all".to_vec()),
        ("empty.png", Vec::new()),
    ] {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        let e = Texture::load(&p).unwrap_err();
        assert!(e.is_input() && e.to_string().contains(name), "{name}: {e}");
    }
}

#[test]
fn case_15_output_size_zero_or_above_the_device_limit() {
    let mut s = Scene::lecture_sphere(4).unwrap();
    s.size = (0, 0);
    assert!(s.validate().unwrap_err().to_string().contains("output size"));
    let mut r = renderer();
    let max = r.device().max_image_dimension();
    s.size = (max + 1, 16);
    let e = r.prepare(&s).err().expect("refused");
    assert!(
        matches!(e, ashade::Error::Limit { .. }) && e.to_string().contains("maxImageDimension2D"),
        "{e}"
    );
    assert_clean(r);
}

#[test]
fn case_16_light_exactly_behind_gives_ambient_only() {
    let mut r = renderer();
    for model in [Model::Lambert, Model::Phong, Model::BlinnPhong] {
        for interp in [Interpolation::Face, Interpolation::Vertex, Interpolation::Pixel] {
            let s = plane_scene(
                shading(interp, model),
                Light::Directional {
                    direction: -DVec3::Y,
                    color: [0.8; 3],
                },
            );
            let f = render_finite(&mut r, &s);
            let want = [0.8f32 * 0.1, 0.3 * 0.1, 0.2 * 0.1];
            let values = covered_values(&s, &f);
            // The plane fills most of the 64×64 view: a check over no pixel would pass anything.
            assert!(
                values.len() > 2000,
                "{model:?}/{interp:?}: only {} pixels covered",
                values.len()
            );
            for v in values {
                for c in 0..3 {
                    assert!(
                        (v[c] - want[c]).abs() < 1e-6,
                        "{model:?}/{interp:?}: {v:?} is not c_r·c_a"
                    );
                }
            }
        }
    }
    assert_clean(r);
}

#[test]
fn case_17_viewer_exactly_opposite_the_light() {
    let mut r = renderer();
    let mut s = Scene::lecture_sphere(24).unwrap();
    // An odd size puts pixel (32, 32)'s centre exactly on the axis: its ray is exactly −Z, so
    // the point it sees has e = +Z = −l exactly and e + l is the zero vector.
    s.size = (65, 65);
    s.set_preset(Preset::BlinnPhong);
    assert_eq!(s.camera.ray_direction(32.5, 32.5, 65, 65), -DVec3::Z);
    // The eye is on +Z, the light straight behind the sphere: e = −l along the axis.
    s.set_light(Light::Directional {
        direction: -DVec3::Z,
        color: [0.8; 3],
    });
    let f = render_finite(&mut r, &s);
    // There the surface faces away from the light: ambient alone, and no NaN from h.
    let centre = f.float.as_ref().unwrap()[32 * 65 + 32];
    let ambient = [0.8f32 * 0.1, 0.3 * 0.1, 0.2 * 0.1];
    for c in 0..3 {
        assert!(
            (centre[c] - ambient[c]).abs() < 1e-6,
            "centre {centre:?}, want {ambient:?}"
        );
    }
    assert_matches_reference("case17", &f.to_rgb8(), &rasterize(&s), 4, 1, 0.01);
    assert_clean(r);
}

#[test]
fn case_18_grazing_light_gives_zero_diffuse_and_specular_continuously() {
    let mut r = renderer();
    let at = |r: &mut Renderer, y: f64| {
        let s = plane_scene(
            shading(Interpolation::Pixel, Model::Phong),
            Light::Directional {
                direction: DVec3::new(1.0, y, 0.0).normalize(),
                color: [0.8; 3],
            },
        );
        let f = render_finite(r, &s);
        covered_values(&s, &f).iter().map(|v| v[0]).fold(0.0f32, f32::max)
    };
    let ambient = 0.8 * 0.1;
    assert!(
        (at(&mut r, 0.0) - ambient).abs() < 1e-6,
        "n·l = 0 must leave ambient only"
    );
    let just_above = at(&mut r, 1e-4);
    assert!(
        just_above >= ambient && just_above - ambient < 1e-3,
        "continuous at grazing: {just_above}"
    );
    assert_clean(r);
}

#[test]
fn case_19_phong_exponent_extremes_are_finite_monotone_and_match_the_reference() {
    let mut r = renderer();
    let mut peak = f32::INFINITY;
    for p in [0.0f32, 1.0, 32.0, 1e4, 1e30] {
        for preset in [Preset::Phong, Preset::BlinnPhong, Preset::Gooch] {
            let mut s = Scene::lecture_sphere(48).unwrap();
            s.size = (96, 96);
            s.set_preset(preset);
            s.set_silhouettes(None);
            s.objects[0].material.shininess = p;
            let f = render_finite(&mut r, &s);
            assert_matches_reference(
                &format!("case19-{preset}-p{p}"),
                &f.to_rgb8(),
                &rasterize(&s),
                4,
                1,
                0.01,
            );
            if preset == Preset::Phong {
                let brightest = f
                    .float
                    .as_ref()
                    .unwrap()
                    .iter()
                    .map(|v| v[0] + v[1] + v[2])
                    .fold(0.0, f32::max);
                assert!(brightest <= peak + 1e-5, "highlight grew with p = {p}");
                peak = brightest;
            }
        }
    }
    assert_clean(r);
}

#[test]
fn case_20_non_uniform_scale_uses_the_inverse_transpose_and_zero_scale_is_refused() {
    let mut r = renderer();
    let mut s = Scene::lecture_sphere(32).unwrap();
    s.size = (64, 64);
    s.set_preset(Preset::Phong);
    s.objects[0].transform = DMat4::from_scale(DVec3::new(1.0, 1.0, 0.001));
    // Squashed flat, the ellipsoid's front faces +Z: its normals must be ≈ +Z (the
    // inverse-transpose), not the sphere's tilted ones (what the plain matrix would give).
    let f = render_finite(&mut r, &s);
    let l = DVec3::ONE.normalize();
    let want = 0.8 * (0.1 + 0.8 * l.z) as f32;
    let centre = f.float.as_ref().unwrap()[32 * 64 + 20];
    assert!((centre[0] - want).abs() < 0.02, "{centre:?} against {want}");
    assert_matches_reference("case20", &f.to_rgb8(), &rasterize(&s), 4, 1, 0.01);
    s.objects[0].transform = DMat4::from_scale(DVec3::new(1.0, 1.0, 0.0));
    assert!(s.validate().unwrap_err().to_string().contains("determinant"));
    assert_clean(r);
}

fn quad(z: f64, colour: [f32; 3]) -> Object {
    let mut m: Mesh = mesh::plane();
    m.name = format!("quad at {z}");
    Object {
        source: MeshSource::Plane,
        mesh: Arc::new(m),
        // The plane faces +Y; turn it to face +Z, make it 2e4 wide and push it to z.
        transform: DMat4::from_translation(DVec3::new(0.0, 0.0, z))
            * DMat4::from_rotation_x(std::f64::consts::FRAC_PI_2)
            * DMat4::from_scale(DVec3::splat(1e4)),
        material: ashade::scene::Material {
            color: colour,
            ..Default::default()
        },
        shading: shading(Interpolation::Face, Model::Lambert),
        silhouettes: None,
        spin: DVec3::ZERO,
        double_sided: None,
        skin: None,
        morph: None,
    }
}

/// Case 21. Two planes 1e-3 apart at distance 1e4 are one f32 step apart in position (the
/// spacing of f32 at 1e4 is 2^-10 ≈ 0.98e-3). The test works out, in f32 as the vertex
/// stage does, the depth n/w each plane gets, and counts the f32 steps between them:
/// reversed-Z keeps 1e-3 at one step, 2e-3 at two, 1e-2 at eleven. Vulkan fixes the depth
/// compare (GREATER, strict) but not how depth is interpolated, so a one-step gap may go
/// either way when the nearer plane is drawn second; from two steps on, the nearer plane
/// must win in both draw orders. At zero steps (coincident planes) the strict compare keeps
/// the plane drawn first, which is what a renderer that lost the gap would show.
#[test]
fn case_21_planes_near_ten_thousand_keep_their_order_to_the_f32_limit() {
    let mut r = renderer();
    let scene = |gap: f64, far: f64, near_first: bool| {
        let mut s = Scene::lecture_sphere(4).unwrap();
        s.size = (32, 32);
        s.camera.near = 1e-4;
        s.camera.far = far;
        s.camera.eye = DVec3::ZERO;
        s.camera.target = -DVec3::Z;
        s.set_light(Light::Directional {
            direction: DVec3::Z,
            color: [1.0; 3],
        });
        s.ambient = [0.0; 3];
        let (near, far) = (quad(-1e4, [1.0, 0.0, 0.0]), quad(-1e4 - gap, [0.0, 1.0, 0.0]));
        s.objects = if near_first { vec![near, far] } else { vec![far, near] };
        s
    };
    // The depth of each plane's first corner, through the f32 uniforms the renderer uploads
    // (model camera-relative, then view-projection), divided by w as the rasteriser does.
    let depth = |s: &Scene, object: usize| -> f32 {
        let o = &s.objects[object];
        let model = (DMat4::from_translation(-s.camera.eye) * o.transform).as_mat4();
        let vp = s.camera.view_projection(1.0).as_mat4();
        let p = o.mesh.positions[0];
        let clip = vp * (model * glam::Vec4::new(p[0], p[1], p[2], 1.0));
        clip.z / clip.w
    };
    let steps = |s: &Scene| {
        let (a, b) = (depth(s, 0), depth(s, 1));
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    };
    // The pixel shows one plane or the other, whole: red (the nearer) or green.
    let red = |r: &mut Renderer, s: &Scene| {
        let px = render_finite(r, s).pixel(16, 16);
        assert!(
            px[..3] == [255, 0, 0] || px[..3] == [0, 255, 0],
            "one plane or the other, not {px:?}"
        );
        px[..3] == [255, 0, 0]
    };
    for far in [1e7, f64::INFINITY] {
        for (gap, want_steps) in [(0.0, 0), (1e-3, 1), (2e-3, 2), (1e-2, 11)] {
            let (first, second) = (scene(gap, far, true), scene(gap, far, false));
            assert_eq!(steps(&first), want_steps, "gap {gap}, far {far}: f32 depth steps");
            let (near_first, near_second) = (red(&mut r, &first), red(&mut r, &second));
            match want_steps {
                0 => assert!(near_first && !near_second, "coincident: the plane drawn first stays"),
                // One f32 step apart, drawn second, the nearer plane may lose: depths one step
                // apart may compare either way once interpolated (the spec's rasterisation
                // precision), so either plane is allowed there, and the test says which.
                1 => {
                    assert!(near_first, "1e-3 apart, nearer first, far {far}");
                    let shown = if near_second {
                        "the nearer plane"
                    } else {
                        "the farther plane"
                    };
                    println!("1e-3 apart (one f32 step), nearer drawn second, far {far}: {shown} shows");
                }
                _ => assert!(near_first && near_second, "{gap} apart ({want_steps} steps), far {far}"),
            }
        }
    }
    assert_clean(r);
}

#[test]
fn case_22_scene_and_camera_at_1e7_render_as_at_the_origin() {
    let mut r = renderer();
    let mut s = Scene::lecture_sphere(32).unwrap();
    s.size = (96, 96);
    s.set_preset(Preset::BlinnPhong);
    s.set_light(Light::Point {
        position: DVec3::new(2.0, 2.0, 2.0),
        color: [0.8; 3],
        falloff: ashade::scene::Falloff::None,
    });
    let home = render_finite(&mut r, &s).to_rgb8();
    let offset = DVec3::splat(1e7);
    s.camera.eye += offset;
    s.camera.target += offset;
    s.objects[0].transform = DMat4::from_translation(offset);
    s.set_light(Light::Point {
        position: DVec3::new(2.0, 2.0, 2.0) + offset,
        color: [0.8; 3],
        falloff: ashade::scene::Falloff::None,
    });
    let away = render_finite(&mut r, &s).to_rgb8();
    assert_matches("case22", &away, &home, 2, 1, 0.005);
    assert_clean(r);
}

/// Case 23. The vertex stage renormalises each corner's normal, so the interpolated sum of
/// unit normals can vanish only on a line, never over an area (a linear function of the
/// barycentrics is zero on a line, a point, or everywhere). Two checks:
/// - opposite normals meeting at an edge midpoint, in every mode: no NaN anywhere;
/// - a triangle whose apex has +X and whose base corners have -X, so n = (2α - 1) X is zero
///   on the line α = 1/2. The view is laid out so that this line runs exactly along a row of
///   pixel centres, with every coordinate and every plane-equation step a power of two, and
///   the interpolated normal there is exactly zero. That row takes the fallback, and must
///   show what the surface's own normal (+Z, toward the eye) gives, not a NaN and not the
///   back side. The test fails if the row does not cancel, so it cannot pass without
///   reaching its case.
#[test]
fn case_23_interpolated_normals_that_cancel_make_no_nan() {
    let triangle = |positions: Vec<[f32; 3]>, normals: Vec<[f32; 3]>| Mesh {
        name: "cancelling".into(),
        positions,
        normals,
        texcoords: None,
        colors: None,
        tangents: None,
        skin: None,
        morphs: None,
        indices: vec![0, 1, 2],
        known_closure: None,
    };
    let mut s = Scene::lecture_sphere(4).unwrap();
    s.size = (64, 64);
    let mut r = renderer();
    let presets = [Preset::Phong, Preset::BlinnPhong, Preset::Gooch, Preset::Gouraud];
    let corners = vec![[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]];
    s.objects[0].mesh = Arc::new(triangle(
        corners,
        vec![[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    ));
    for preset in presets {
        s.set_preset(preset);
        render_finite(&mut r, &s);
    }

    // Eye at 2 on +Z, 90° field of view: world (x, y, 0) lands at pixel (32 + 16x, 32 - 16y).
    // Apex y = 31/32 is pixel row 16.5, base y = -33/32 is row 48.5: α = 1/2 on row 32.5.
    s.camera.eye = DVec3::new(0.0, 0.0, 2.0);
    s.camera.target = DVec3::ZERO;
    s.camera.up = DVec3::Y;
    s.camera.fov_y_deg = 90.0;
    s.set_light(Light::Directional {
        direction: DVec3::new(1.0, 0.0, 2.0).normalize(),
        color: [0.8; 3],
    });
    let corners = vec![
        [0.0, 31.0 / 32.0, 0.0],
        [-1.0, -33.0 / 32.0, 0.0],
        [1.0, -33.0 / 32.0, 0.0],
    ];
    let cancelling = Arc::new(triangle(
        corners.clone(),
        vec![[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
    ));
    let facing = Arc::new(triangle(corners, vec![[0.0, 0.0, 1.0]; 3]));
    for preset in [Preset::Phong, Preset::BlinnPhong, Preset::Gooch] {
        s.set_preset(preset);
        s.objects[0].mesh = cancelling.clone();
        let got = render_finite(&mut r, &s).float.unwrap();
        s.objects[0].mesh = facing.clone();
        let want = render_finite(&mut r, &s).float.unwrap();
        let row = |img: &[[f32; 4]]| img[32 * 64..33 * 64].to_vec();
        let (got, want) = (row(&got), row(&want));
        let background = want[0];
        let covered: Vec<usize> = (0..64).filter(|&x| want[x] != background).collect();
        assert!(
            covered.len() >= 12,
            "{preset:?}: only {} pixels on the row",
            covered.len()
        );
        for x in covered {
            let off = (0..3).map(|c| (got[x][c] - want[x][c]).abs()).fold(0.0, f32::max);
            assert!(
                off <= 1.0 / 255.0,
                "{preset:?}: pixel ({x}, 32) is {:?} where the normal cancels; the surface's own normal gives {:?}",
                got[x],
                want[x]
            );
        }
    }
    assert_clean(r);
}

#[test]
fn case_24_overbright_light_and_ambient_are_clamped() {
    let mut r = renderer();
    let mut s = Scene::lecture_sphere(24).unwrap();
    s.size = (64, 64);
    s.set_preset(Preset::Phong);
    s.set_light(Light::Directional {
        direction: DVec3::ONE.normalize(),
        color: [5.0; 3],
    });
    s.ambient = [2.0; 3];
    let f = render_finite(&mut r, &s);
    // The raw values exceed 1; the stored 8-bit image is clamp(c, 0, 1), as the reference.
    assert!(f.float.as_ref().unwrap().iter().any(|v| v[0] > 1.0));
    s.output = OutputFormat::Unorm;
    let stored = r.render(&s).unwrap();
    assert_matches_reference("case24", &stored.to_rgb8(), &rasterize(&s), 4, 1, 0.01);
    assert_clean(r);
}

#[test]
fn case_25_bad_light_camera_or_fov_is_rejected() {
    let d = dir("c25");
    let scene = |light: &str, camera: &str| {
        let p = write(
            &d,
            "s.toml",
            &format!("[camera]\n{camera}\n[[light]]\n{light}\n[[object]]\nmesh = \"sphere\"\n"),
        );
        Scene::load(&p).err().map(|e| e.to_string())
    };
    let ok_cam = "eye = [0, 0, 3]\ntarget = [0, 0, 0]";
    let ok_light = "type = \"directional\"\ndirection = [1, 1, 1]";
    assert!(scene(ok_light, ok_cam).is_none());
    assert!(scene("type = \"directional\"\ndirection = [0, 0, 0]", ok_cam)
        .unwrap()
        .contains("direction"));
    assert!(scene("type = \"directional\"\ndirection = [nan, 0, 0]", ok_cam)
        .unwrap()
        .contains("direction"));
    assert!(scene(ok_light, "eye = [nan, 0, 3]\ntarget = [0, 0, 0]")
        .unwrap()
        .contains("eye"));
    for fov in ["0", "180", "-1", "nan"] {
        let e = scene(ok_light, &format!("{ok_cam}\nfov_y = {fov}")).unwrap_or_else(|| panic!("fov {fov} accepted"));
        assert!(e.contains("fov"), "{fov}: {e}");
    }
}

#[test]
fn case_26_every_mode_under_validation_reports_nothing() {
    let mut r = renderer();
    for preset in Preset::ALL {
        for samples in r.supported_sample_counts().into_iter().filter(|&n| n <= 4) {
            let mut s = Scene::lecture_sphere(16).unwrap();
            s.size = (64, 64);
            s.samples = samples;
            s.set_preset(preset);
            s.set_silhouettes(Some(Default::default()));
            r.render(&s).unwrap();
        }
    }
    assert_clean(r);
}

/// The process's resident memory, KiB, from /proc/self/statm. Panics when /proc cannot
/// tell: a memory check that read nothing would pass without measuring anything.
fn resident_kib() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("case 27 needs /proc/self/statm");
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .expect("resident pages");
    assert!(pages > 0, "resident memory read as {pages} pages");
    pages * 4
}

#[test]
fn case_27_two_hundred_create_render_destroy_cycles_stay_flat() {
    let mut s = Scene::lecture_sphere(8).unwrap();
    s.size = (32, 32);
    s.set_preset(Preset::Gooch);
    let mut after_warmup = 0;
    for cycle in 0..200 {
        let mut r = renderer();
        r.render(&s).unwrap();
        assert_clean(r);
        if cycle == 19 {
            after_warmup = resident_kib();
        }
    }
    let end = resident_kib();
    println!("resident memory: {after_warmup} KiB after 20 cycles, {end} KiB after 200");
    assert!(
        end < after_warmup + 32 * 1024,
        "memory grew by {} KiB over 180 cycles",
        end - after_warmup
    );
}
