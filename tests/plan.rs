//! The render plan is what a render builds: for a varied set of scenes, what the Vulkan layer
//! counts as created by `prepare` and the first frame equals the plan, kind by kind; with the
//! staging path forced, one prepare of 2,000 objects makes one upload submission and draws
//! the same image as the mapped path.

mod common;

use std::path::Path;
use std::sync::Arc;

use ash::vk::ObjectType;
use ashade::plan::{Kind, Memory};
use ashade::scene::{MeshSource, Object};
use ashade::{DrawOptions, NormalFormat, PrepareOptions, Renderer, Scene};
use common::{assert_clean, differing_pixels, renderer};

fn asset(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(rel)
}

/// What the device has created so far, by the kinds a plan lists.
fn counts(r: &Renderer) -> [u64; 10] {
    [
        ObjectType::BUFFER,
        ObjectType::IMAGE,
        ObjectType::PIPELINE,
        ObjectType::SHADER_MODULE,
        ObjectType::RENDER_PASS,
        ObjectType::FRAMEBUFFER,
        ObjectType::DESCRIPTOR_POOL,
        ObjectType::DESCRIPTOR_SET,
        ObjectType::SAMPLER,
        ObjectType::QUEUE,
    ]
    .map(|k| r.device().created(k))
}

/// Plans `scene` on a fresh renderer, prepares the plan and draws one frame, then checks that
/// everything created after planning (the budget's thumbnails are drawn while planning) is
/// what the plan lists.
fn built_as_planned(what: &str, scene: &Scene, options: PrepareOptions) -> ashade::Plan {
    let mut r = renderer();
    let plan = r.plan(scene, options).unwrap_or_else(|e| panic!("{what}: {e}"));
    let before = counts(&r);
    let shadowed = plan.shadows.is_some() as usize;
    let prepared = r.prepare_plan(&plan).unwrap();
    r.draw_with(&prepared, options.draw).unwrap();
    let after = counts(&r);
    let made: Vec<u64> = after.iter().zip(before).map(|(a, b)| a - b).collect();
    let planned = [
        plan.buffers(),
        plan.count(Kind::Image),
        plan.pipelines.len(),
        plan.shader_modules.len(),
        1 + shadowed,     // the render pass, and the shadow pass
        1 + 2 * shadowed, // the frame slot's framebuffer, and each slot's shadow atlas's
        1,                // the descriptor pool
        plan.descriptor_sets(),
        plan.samplers,
        plan.upload_submissions + 1, // the frame's own submission
    ]
    .map(|n| n as u64);
    assert_eq!(
        made, planned,
        "{what}: created (buffers, images, pipelines, modules, passes, framebuffers, pools, sets, samplers, submissions) vs the plan:\n{plan}"
    );
    assert_eq!(prepared.uploaded_bytes(), plan.upload_bytes(), "{what}");
    drop(prepared);
    assert_clean(r);
    plan
}

fn with_object(mut scene: Scene, source: MeshSource, x: f64) -> Scene {
    let mut o: Object = scene.objects[0].clone();
    o.mesh = Arc::new(ashade::scene::build_mesh(&source).unwrap());
    o.source = source;
    o.transform = glam::DMat4::from_translation(glam::DVec3::new(x, 0.0, 0.0));
    scene.objects.push(o);
    scene
}

#[test]
fn what_a_render_creates_is_its_plan_kind_by_kind() {
    let mut sphere = Scene::lecture_sphere(16).unwrap();
    sphere.size = (96, 96);
    let phong = |mut s: Scene| {
        s.set_preset(ashade::shading::Preset::Phong);
        s
    };

    // A closed sphere and an open plane in one mode: one pipeline per cull mode.
    let open_closed = phong(with_object(sphere.clone(), MeshSource::Plane, 1.5));
    let plan = built_as_planned("open and closed", &open_closed, PrepareOptions::default());
    assert_eq!(plan.pipelines.len(), 2, "{plan}");

    // Octahedral normals: 16 B a vertex, as uploaded.
    let oct = PrepareOptions {
        normals: NormalFormat::Oct16,
        ..Default::default()
    };
    let plan = built_as_planned("oct16", &phong(sphere.clone()), oct);
    assert_eq!(plan.pipelines[0].bytes_per_vertex, 16, "{plan}");
    assert!(plan.to_string().contains("(16 bytes per vertex)"), "{plan}");

    // Textures, silhouettes, six modes, two lights.
    let mut showcase = Scene::load(&asset("showcase.toml")).unwrap();
    showcase.size = (120, 80);
    let plan = built_as_planned("showcase", &showcase, PrepareOptions::default());
    assert!(plan.samplers >= 1 && plan.count(Kind::Image) > 2, "{plan}");

    // Vertex colours: a pipeline of their own beside the same mode without them.
    let mut coloured = sphere.clone();
    let mut o = coloured.objects[0].clone();
    let mut mesh = (*o.mesh).clone();
    mesh.colors = Some(vec![[0.5, 1.0, 0.25]; mesh.positions.len()]);
    o.mesh = Arc::new(mesh);
    coloured.objects.push(o);
    let plan = built_as_planned("vertex colours", &coloured, PrepareOptions::default());
    assert_eq!(plan.pipelines.len(), 2, "{plan}");

    // A normal map: a tangent per vertex and the map's binding only in its own pipeline, with
    // and without the base colour texture; the plain sphere beside it builds as before.
    let mut bumpy = phong(sphere.clone());
    let mut o = bumpy.objects[0].clone();
    let mut mesh = (*o.mesh).clone();
    assert!(mesh.generate_tangents());
    o.mesh = Arc::new(mesh);
    o.material.normal_map = Some(ashade::scene::NormalMap {
        texture: ashade::scene::Texture::checker(),
        scale: 1.0,
        material: "test".into(),
    });
    bumpy.objects.push(o);
    let plan = built_as_planned("normal map", &bumpy, PrepareOptions::default());
    let [plain, mapped] = &plan.pipelines[..] else {
        panic!("{plan}")
    };
    assert!(!plain.normal_mapped && !plain.attributes.contains(&"tangent"), "{plan}");
    assert_eq!(
        mapped.attributes,
        ["position", "normal", "texcoord", "tangent"],
        "{plan}"
    );
    assert_eq!((mapped.bytes_per_vertex, mapped.normal_mapped), (48, true), "{plan}");
    assert_eq!(plan.descriptor_sets_per_slot, 3, "{plan}");
    let mut textured = bumpy.clone();
    textured.set_preset(ashade::shading::Preset::Textured);
    let plan = built_as_planned("normal map and texture", &textured, PrepareOptions::default());
    assert!(plan.to_string().contains("texture bound, normal map bound"), "{plan}");
    // Material maps: their three bindings beside the texture, in a pipeline of their own; a
    // map the object lacks is the one shared white texel.
    let mut mapped = textured.clone();
    for o in &mut mapped.objects {
        o.shading.model = ashade::shading::Model::BlinnPhong;
        o.material.maps = Some(ashade::scene::MaterialMaps {
            base: [1.0; 3],
            metal_roughness: ashade::scene::Texture::checker(),
            metallic: 1.0,
            roughness: 0.5,
            occlusion: ashade::scene::Texture::white(false),
            emissive: ashade::scene::Texture::white(true),
            material: "test".into(),
        });
    }
    let plan = built_as_planned("material maps", &mapped, PrepareOptions::default());
    assert!(plan.pipelines.iter().all(|p| p.material_mapped), "{plan}");
    assert!(
        plan.to_string()
            .contains("texture bound, normal map bound, material maps bound"),
        "{plan}"
    );
    // The checker (base colour and metallic-roughness), the normal map's, two white texels.
    assert_eq!(
        plan.count(Kind::Image),
        3 + plan.targets.iter().filter(|r| r.kind == Kind::Image).count(),
        "{plan}"
    );

    // A skinned arm (glTF) beside the sphere: joints and weights in its pipeline alone, and
    // per frame slot one buffer of its joint matrices; the sphere builds as before.
    let mut arm = Scene::from_gltf(&asset("models/skinned.gltf")).unwrap();
    arm.size = (96, 96);
    arm.objects.push(sphere.objects[0].clone());
    let plan = built_as_planned("skinned", &arm, PrepareOptions::default());
    let skinned: Vec<_> = plan
        .pipelines
        .iter()
        .filter(|p| p.attributes.contains(&"joints"))
        .collect();
    assert_eq!(skinned.len(), 1, "{plan}");
    assert_eq!(
        skinned[0].attributes,
        ["position", "normal", "joints", "weights"],
        "{plan}"
    );
    assert_eq!(skinned[0].bytes_per_vertex, 48, "{plan}");
    let joints: Vec<_> = plan
        .uploads
        .iter()
        .filter(|r| r.what.starts_with("joint matrices"))
        .collect();
    assert_eq!(joints.len(), 2, "{plan}");
    assert!(
        joints
            .iter()
            .all(|r| r.bytes == 16384 && r.kind == Kind::Buffer(Memory::Mapped)),
        "{plan}"
    );
    assert_eq!(plan.descriptor_sets_per_slot, 3, "{plan}");
    let plain = built_as_planned("the sphere alone", &phong(sphere.clone()), PrepareOptions::default());
    assert!(!plain.to_string().contains("joint"), "{plain}");
    assert_eq!(plain.descriptor_sets_per_slot, 1, "{plain}");
    // Animated morph weights: the targets' displacements in the vertices, the weights in a
    // block per frame slot.
    let mut morphed = phong(sphere.clone());
    let mut mesh = (*morphed.objects[0].mesh).clone();
    mesh.morphs = Some(vec![ashade::mesh::Displacement::default(); mesh.positions.len()]);
    morphed.objects[0].mesh = Arc::new(mesh);
    morphed.objects[0].morph = Some([0.5, 0.0, 0.0, 0.0]);
    let plan = built_as_planned("morphed", &morphed, PrepareOptions::default());
    assert_eq!(plan.pipelines[0].bytes_per_vertex, 24 + 96, "{plan}");
    let weights: Vec<_> = plan
        .uploads
        .iter()
        .filter(|r| r.what.starts_with("morph weights"))
        .collect();
    assert!(weights.len() == 2 && weights.iter().all(|r| r.bytes == 256), "{plan}");

    // Shadow maps: per frame slot an atlas of the light's one view and its block, one
    // depth-only pipeline for the casters' one vertex stride, the shadow set and its
    // comparison sampler; the same scene without them builds none of it.
    let mut shadowed = with_object(phong(sphere.clone()), MeshSource::Plane, 0.0);
    shadowed.objects[1].transform = glam::DMat4::from_translation(glam::DVec3::new(0.0, -1.2, 0.0))
        * glam::DMat4::from_scale(glam::DVec3::splat(2.0));
    shadowed.shadows = Some(ashade::scene::Shadows {
        resolution: 256,
        ..Default::default()
    });
    let plan = built_as_planned("shadowed", &shadowed, PrepareOptions::default());
    let shadow = plan.shadows.as_ref().expect("a shadow plan");
    assert_eq!((shadow.views, shadow.atlas()), (1, (256, 256)), "{plan}");
    let atlases: Vec<_> = (plan.uploads.iter())
        .filter(|r| r.what.starts_with("shadow atlas"))
        .collect();
    assert!(
        atlases.len() == 2 && atlases.iter().all(|r| r.bytes == 256 * 256 * 4),
        "{plan}"
    );
    let depth_only: Vec<_> = (plan.pipelines.iter())
        .filter(|p| p.name.starts_with("shadow pass"))
        .collect();
    assert_eq!(depth_only.len(), 1, "{plan}");
    assert!(
        plan.pipelines
            .iter()
            .filter(|p| !p.name.starts_with("shadow pass"))
            .all(|p| p.name.contains("shadow maps")),
        "{plan}"
    );
    assert_eq!(plan.descriptor_sets_per_slot, 2 + 1, "{plan}");
    shadowed.shadows = None;
    let plain = built_as_planned("unshadowed", &shadowed, PrepareOptions::default());
    assert!(
        plain.shadows.is_none() && !plain.to_string().contains("shadow"),
        "{plain}"
    );
    // A point light: six views, tiled 3 × 2.
    let mut point = shadowed.clone();
    point.lights = vec![ashade::scene::Light::Point {
        position: glam::DVec3::new(1.0, 2.0, 1.0),
        color: [0.8; 3],
        falloff: ashade::scene::Falloff::None,
    }];
    point.shadows = Some(ashade::scene::Shadows {
        resolution: 128,
        ..Default::default()
    });
    let plan = built_as_planned("point-shadowed", &point, PrepareOptions::default());
    let shadow = plan.shadows.as_ref().expect("a shadow plan");
    assert_eq!(
        (shadow.views, shadow.grid, shadow.atlas()),
        (6, (3, 2), (384, 256)),
        "{plan}"
    );

    // Lit per vertex, the map is not drawn: nothing is built for it.
    let mut gouraud = bumpy.clone();
    gouraud.set_preset(ashade::shading::Preset::Gouraud);
    let plan = built_as_planned("normal map, Gouraud", &gouraud, PrepareOptions::default());
    assert!(plan.pipelines.iter().all(|p| !p.normal_mapped), "{plan}");
    assert_eq!(plan.descriptor_sets_per_slot, 2, "{plan}");

    // MSAA shaded per sample, with every output pass (multisampled depth from a fragment
    // output); then every pass at one sample (depth copied from the attachment).
    let every_pass = DrawOptions {
        depth: true,
        normal: true,
        id: true,
        ..Default::default()
    };
    let mut msaa = phong(sphere.clone());
    msaa.samples = 4;
    msaa.sample_shading = true;
    let passes = PrepareOptions {
        draw: every_pass,
        ..Default::default()
    };
    let plan = built_as_planned("MSAA per sample, every pass", &msaa, passes);
    assert!(plan.pipelines[0].name.contains("shaded per sample"), "{plan}");
    built_as_planned("every pass", &phong(sphere.clone()), passes);

    // A glTF file with its own camera.
    let gltf = Scene::open(&asset("conform/sphere.glb"), false).unwrap();
    let mut gltf = gltf;
    gltf.use_camera("orthographic").unwrap();
    built_as_planned("glTF", &gltf, PrepareOptions::default());

    // A budgeted scene: the choice is part of the plan, and what it draws.
    let mut budgeted = phong(Scene::lecture_sphere(64).unwrap());
    budgeted.max_error = Some(0.02);
    let plan = built_as_planned("budgeted", &budgeted, PrepareOptions::default());
    let choice = plan.budget.as_ref().expect("the scene's max_error is followed");
    assert_eq!(
        plan.scene().triangle_count() as f64,
        choice.objects[0].triangles,
        "{choice}"
    );
    assert!(plan.scene().triangle_count() < budgeted.triangle_count(), "{choice}");
}

#[test]
fn one_staged_prepare_of_2000_objects_is_one_submission_and_the_mapped_image() {
    let mut scene = Scene::lecture_sphere(4).unwrap();
    scene.size = (128, 128);
    let base = scene.objects[0].clone();
    scene.objects.clear();
    for k in 0..2000 {
        let mut o = base.clone();
        // A 40 × 50 grid of small spheres, each its own mesh (nothing shared).
        let (x, y) = ((k % 50) as f64 / 50.0 * 2.4 - 1.2, (k / 50) as f64 / 40.0 * 2.4 - 1.2);
        o.mesh = Arc::new((*base.mesh).clone());
        o.transform = glam::DMat4::from_translation(glam::DVec3::new(x, y, 0.0))
            * glam::DMat4::from_scale(glam::DVec3::splat(0.02));
        scene.objects.push(o);
    }
    let staged = PrepareOptions {
        staged: true,
        ..Default::default()
    };
    let plan = built_as_planned("2,000 staged objects", &scene, staged);
    assert_eq!(plan.upload_submissions, 1, "{plan}");
    assert_eq!(plan.count(Kind::Buffer(Memory::Device)), 4000);
    let mut r = renderer();
    let mapped = r.render(&scene).unwrap();
    let p = r.prepare_with(&scene, staged).unwrap();
    assert!(p.staged());
    let staged_frame = r.draw(&p).unwrap();
    assert_eq!(differing_pixels(&mapped, &staged_frame), 0);
    drop(p);
    assert_clean(r);
}
