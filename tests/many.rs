//! Scenes of thousands of objects and meshes: every buffer and image is sub-allocated from a
//! few memory blocks, far below `maxMemoryAllocationCount` (4096 on many GPUs), and the
//! Best Practices layer (on in every test) finds nothing to say about it.

mod common;

use std::sync::Arc;

use ashade::mesh::Mesh;
use ashade::shading::Preset;
use ashade::Scene;
use common::{assert_clean, lit_pixels, renderer};
use glam::{DMat4, DVec3};

/// `n` objects on a grid in the canonical camera's view, each with the mesh `mesh(k)`.
fn grid(n: usize, mesh: impl Fn(usize) -> Arc<Mesh>) -> Scene {
    let mut scene = Scene::lecture_sphere(4).unwrap();
    scene.size = (96, 96);
    scene.set_preset(Preset::Gouraud);
    let template = scene.objects[0].clone();
    let side = (n as f64).sqrt().ceil();
    scene.objects = (0..n)
        .map(|k| {
            let (i, j) = ((k as f64 % side), (k as f64 / side).floor());
            let at = DVec3::new((i + 0.5) / side * 2.0 - 1.0, (j + 0.5) / side * 2.0 - 1.0, 0.0);
            let mut o = template.clone();
            o.mesh = mesh(k);
            o.transform = DMat4::from_translation(at) * DMat4::from_scale(DVec3::splat(0.8 / side));
            o
        })
        .collect();
    scene
}

#[test]
fn five_thousand_objects_render_from_a_few_memory_blocks() {
    let sphere = Arc::new(ashade::mesh::uv_sphere(4).unwrap());
    let scene = grid(5000, |_| sphere.clone());
    let mut r = renderer();
    let frame = r.render(&scene).unwrap();
    let blocks = r.device().memory_blocks();
    println!(
        "5000 objects: {blocks} memory blocks, {} lit pixels",
        lit_pixels(&frame)
    );
    assert!(blocks <= 8, "{blocks} memory blocks for 5000 objects");
    assert!(lit_pixels(&frame) > 2000, "the grid is drawn");
    assert_clean(r);
}

#[test]
fn two_thousand_distinct_meshes_render_from_a_few_memory_blocks() {
    // Distinct meshes (each its own vertex and index buffer: 4000 buffers, which one
    // allocation each would have taken to the limit).
    let scene = grid(2000, |k| {
        let mut m = ashade::mesh::uv_sphere(3 + (k % 3) as u32).unwrap();
        m.name = format!("sphere {k}");
        Arc::new(m)
    });
    let mut r = renderer();
    let prepared = r.prepare(&scene).unwrap();
    let blocks = r.device().memory_blocks();
    println!("2000 meshes: {blocks} memory blocks");
    assert!(blocks <= 8, "{blocks} memory blocks for 2000 meshes");
    let frame = r.draw(&prepared).unwrap();
    assert!(lit_pixels(&frame) > 2000, "the grid is drawn");
    drop(prepared);
    assert_clean(r);
}
