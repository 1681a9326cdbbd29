//! Reading a frame in place (a linear colour image the host maps, on a CPU device) gives the
//! very bytes the copy to a readback buffer gives, in every output format, at a width whose
//! rows may be padded, with coverage read back beside it.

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
