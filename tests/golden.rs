//! Golden images: regression checks, not conformance. Each golden is this renderer's own
//! output, blessed from an earlier build, so a match says the image has not changed, not that
//! it is right; what is right is judged against the f64 reference in tests/conformance.rs and
//! `ashade conform`, and only those count as conformance.

mod common;

use std::path::Path;

use ashade::conform::{self, Shape};
use ashade::shading::Preset;
use common::{assert_clean, assert_matches, renderer};

/// A handful of renders kept in tests/golden/. `ASHADE_BLESS=1 cargo test --test golden`
/// rewrites them; a missing one fails.
#[test]
fn golden_images() {
    let bless = std::env::var("ASHADE_BLESS").is_ok_and(|v| v == "1");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let mut r = renderer();
    let cases: [(&str, Shape, Preset); 5] = [
        ("sphere-flat", Shape::Sphere, Preset::Flat),
        ("sphere-phong", Shape::Sphere, Preset::Phong),
        ("sphere-gooch", Shape::Sphere, Preset::Gooch),
        ("torus-blinn-phong", Shape::Torus, Preset::BlinnPhong),
        ("spot-textured", Shape::Spot, Preset::Textured),
    ];
    for (name, shape, preset) in cases {
        let mut scene = conform::shape_scene(shape).unwrap();
        scene.set_preset(preset);
        let actual = r.render(&scene).unwrap().to_rgb8();
        let path = dir.join(format!("{name}.png"));
        if bless {
            std::fs::create_dir_all(&dir).unwrap();
            ashade::Frame::from_rgb8(&actual).save_png(&path).unwrap();
            println!("blessed {}", path.display());
            continue;
        }
        let golden = image::open(&path)
            .unwrap_or_else(|e| {
                panic!(
                    "golden {} missing or unreadable ({e}); run ASHADE_BLESS=1",
                    path.display()
                )
            })
            .to_rgb8();
        // llvmpipe is deterministic on one machine but not bit-identical across CPUs (its
        // LLVM code generation follows the host's vector width): 2/255 within 1 px.
        assert_matches(&format!("golden-{name}"), &actual, &golden, 2, 1, 0.005);
    }
    assert_clean(r);
}
