//! Reading a frame in place (a linear colour image the host maps, on a CPU device) gives the
//! very bytes the copy to a readback buffer gives, in every output format, at a width whose
//! rows may be padded, with coverage read back beside it. Meshes copied into device-local
//! memory through a staging buffer, as on a discrete GPU, draw the same bytes as meshes the
//! host wrote in place.

mod common;

use ashade::scene::OutputFormat;
use ashade::shading::Preset;
use ashade::{DrawOptions, PrepareOptions, Readback, Scene};
use common::{assert_clean, renderer};

#[test]
fn in_place_and_copied_readback_agree_byte_for_byte() {
    let mut r = renderer();
    let cpu = r.device().info().kind == ash::vk::PhysicalDeviceType::CPU;
    for output in [OutputFormat::Unorm, OutputFormat::Srgb, OutputFormat::Float] {
        let mut s = Scene::lecture_sphere(24).unwrap();
        s.size = (97, 61);
        s.set_preset(Preset::BlinnPhong);
        s.output = output;
        let copy = r
            .prepare_with(
                &s,
                PrepareOptions {
                    readback: Readback::Copy,
                    ..Default::default()
                },
            )
            .unwrap();
        let auto = r.prepare(&s).unwrap();
        assert!(!copy.reads_in_place());
        assert_eq!(auto.reads_in_place(), cpu, "in place exactly on a CPU device");
        let options = DrawOptions {
            coverage: true,
            ..Default::default()
        };
        let (a, b) = (
            r.draw_with(&copy, options).unwrap(),
            r.draw_with(&auto, options).unwrap(),
        );
        assert_eq!(a.rgba.len(), 97 * 61 * 4);
        assert!(a.rgba == b.rgba, "{output:?}: the pixels differ");
        assert_eq!(a.float, b.float);
        assert_eq!(a.covered, b.covered);
        let lit = b.covered.as_ref().unwrap().iter().filter(|&&c| c).count();
        assert!(lit > 1000, "the sphere covers the frame ({lit} px)");
    }
    // Multisampled frames resolve into an image that is copied out.
    let mut s = Scene::lecture_sphere(24).unwrap();
    s.size = (64, 64);
    s.samples = 4;
    assert!(!r.prepare(&s).unwrap().reads_in_place());
    assert_clean(r);
}

#[test]
fn meshes_uploaded_through_staging_draw_the_same_bytes() {
    let mut r = renderer();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models");
    let mut spot = Scene::from_obj(&dir.join("spot/spot.obj")).unwrap();
    spot.set_preset(Preset::Textured);
    let mut gooch = Scene::lecture_sphere(32).unwrap();
    gooch.set_preset(Preset::Gooch);
    for (name, mut s) in [
        ("spot", spot),
        ("gooch sphere", gooch),
        ("flat", Scene::lecture_sphere(16).unwrap()),
    ] {
        s.size = (128, 96);
        let staged = r
            .prepare_with(
                &s,
                PrepareOptions {
                    staged: true,
                    ..Default::default()
                },
            )
            .unwrap();
        let direct = r.prepare(&s).unwrap();
        assert!(staged.staged(), "{name}: staging asked for");
        let cpu = r.device().info().kind == ash::vk::PhysicalDeviceType::CPU;
        assert!(
            !(cpu && direct.staged()),
            "{name}: a CPU device's memory is written in place"
        );
        let (a, b) = (r.draw(&staged).unwrap(), r.draw(&direct).unwrap());
        assert!(common::lit_pixels(&a) > 500, "{name}: drawn");
        assert!(a.rgba == b.rgba, "{name}: staged and direct meshes differ");
    }
    assert_clean(r);
}
