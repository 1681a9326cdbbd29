//! Shared by the integration tests: a renderer with validation always on, the check that it
//! reported nothing, and an exact f64 ray cast against a mesh.
#![allow(dead_code)] // each test binary uses a different subset

use std::sync::Arc;

use ashade::vk::{DeviceSelector, ValidationLog};
use ashade::{Renderer, RendererDesc};
use glam::DVec3;

/// A renderer on the default device with the validation layer on. Panics — failing the
/// test — when there is no Vulkan device or no validation layer: a test never passes by
/// finding nothing to test.
pub fn renderer() -> Renderer {
    match Renderer::new(&RendererDesc {
        device: DeviceSelector::Best,
        validation: true,
    }) {
        Ok(r) => r,
        Err(e) => panic!(
            "no Vulkan renderer for the test: {e} (run `make test`, which installs lavapipe and the validation layers)"
        ),
    }
}

/// Drops the renderer, then asserts the layer sent no error and no warning, destruction
/// (leak reports) included.
pub fn assert_clean(renderer: Renderer) {
    let log: Arc<ValidationLog> = renderer.validation_log();
    drop(renderer);
    assert_eq!(
        (log.errors(), log.warnings()),
        (0, 0),
        "validation messages:\n{}",
        log.messages().join("\n")
    );
}

/// round(255 clamp(c, 0, 1)), the value a UNORM attachment stores (±1 allowed by Vulkan).
pub fn unorm(c: f64) -> i32 {
    (255.0 * c.clamp(0.0, 1.0)).round() as i32
}

/// The nearest triangle hit by the ray, as (triangle, distance), Möller–Trumbore in f64.
pub fn ray_cast(mesh: &ashade::mesh::Mesh, origin: DVec3, dir: DVec3) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle(t).map(|i| mesh.position(i));
        let (e1, e2) = (b - a, c - a);
        let p = dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-15 {
            continue;
        }
        let s = origin - a;
        let u = s.dot(p) / det;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(e1);
        let v = dir.dot(q) / det;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let dist = e2.dot(q) / det;
        if dist > 0.0 && best.is_none_or(|(_, d)| dist < d) {
            best = Some((t, dist));
        }
    }
    best
}
