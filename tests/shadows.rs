//! Shadow maps against the reference's exact shadow rays (docs/shadows.md): a sphere over a
//! plane under each light kind at every map size the bench runs and with each filter; a lit
//! plane with no acne down to the grazing limit; and the extremes of shared/extremes.md's
//! shadow rows. Each comparison is `conform`'s: the strict tolerance outside the band of a
//! shadow edge that the map's texels allow, the shadowed-to-lit range inside it.

mod common;

use ashade::conform::shadows::{scene, ShadowCase};
use ashade::conform::{compare_with_raster, Status};
use ashade::scene::{Falloff, Light, Shadows};
use ashade::shading::Preset;
use common::{assert_clean, renderer};
use glam::{DMat4, DVec3};

/// Map sizes from the bench's; it runs 4096² too, but not for a point light (its six views
/// would need an atlas 12288 wide).
const RESOLUTIONS: [u32; 4] = [256, 512, 1024, 2048];

fn shadows(resolution: u32, kernel: u32) -> Shadows {
    Shadows {
        resolution,
        kernel,
        ..Default::default()
    }
}

/// Renders `s` and holds it to the reference; the outcome's detail.
fn matches(r: &mut ashade::Renderer, what: &str, s: &ashade::Scene) -> String {
    let o = compare_with_raster(r, s).unwrap_or_else(|e| panic!("{what}: {e}"));
    if let (Status::Fail, Some([expected, actual, difference])) = (&o.status, &o.images) {
        let images = common::write_failure(what, expected, actual, difference);
        panic!("{what}: {} ({images})", o.detail);
    }
    assert_eq!(o.status, Status::Pass, "{what}: {}", o.detail);
    o.detail
}

/// The exact shadow is there: pixels in it, as the reference's detail counts them.
fn in_shadow(detail: &str) -> usize {
    let n = detail
        .split(" px in exact shadow")
        .next()
        .and_then(|d| d.rsplit(' ').next());
    n.and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no shadow count in {detail}"))
}

#[test]
fn a_sphere_over_a_plane_matches_the_exact_shadow_under_each_light_at_every_map_size() {
    let mut r = renderer();
    for case in [ShadowCase::Directional, ShadowCase::Spot, ShadowCase::Point] {
        // The default 3 × 3 filter at every size; the narrowest and a wider one at the
        // coarsest, where their bands differ most in pixels.
        let finest = (case != ShadowCase::Point).then_some((4096, 3));
        let runs = (RESOLUTIONS.iter().map(|&n| (n, 3)))
            .chain(finest)
            .chain([(RESOLUTIONS[0], 1), (RESOLUTIONS[0], 5)]);
        for (resolution, kernel) in runs {
            let what = format!("{case:?}, {resolution}², {kernel}×{kernel} PCF");
            let s = scene(case, Preset::BlinnPhong, shadows(resolution, kernel)).unwrap();
            let detail = matches(&mut r, &what, &s);
            assert!(in_shadow(&detail) > 400, "{what}: {detail}");
        }
    }
    assert_clean(r);
}

/// A plane lit from θ off its normal, alone (it casts on nothing but itself): with shadows
/// on, every pixel is what it is with them off, down to 88° at every map size and filter.
#[test]
fn a_lit_plane_shows_no_acne_down_to_the_grazing_limit() {
    let mut r = renderer();
    for deg in [0.0f64, 30.0, 60.0, 75.0, 85.0, 88.0] {
        let mut s = scene(ShadowCase::Directional, Preset::BlinnPhong, Shadows::default()).unwrap();
        s.objects.remove(0);
        let a = deg.to_radians();
        s.lights = vec![Light::Directional {
            direction: DVec3::new(a.sin() * 0.6, a.cos(), a.sin() * 0.8),
            color: [0.8; 3],
        }];
        s.shadows = None;
        let unshadowed = r.render(&s).unwrap();
        for resolution in [RESOLUTIONS[0], RESOLUTIONS[3]] {
            for kernel in [1, 3, 5, 9] {
                s.shadows = Some(shadows(resolution, kernel));
                let shadowed = r.render(&s).unwrap();
                let acne = (shadowed.rgba.chunks(4).zip(unshadowed.rgba.chunks(4)))
                    .filter(|(a, b)| (0..3).any(|c| a[c].abs_diff(b[c]) > 1))
                    .count();
                assert_eq!(
                    acne, 0,
                    "{deg}° from the normal, {resolution}², {kernel}×{kernel}: acne"
                );
            }
        }
    }
    assert_clean(r);
}

/// shared/extremes.md's shadow rows, each against the reference.
#[test]
fn shadow_extremes_match_the_reference() {
    let mut r = renderer();
    let base = || scene(ShadowCase::Directional, Preset::BlinnPhong, shadows(1024, 3)).unwrap();
    let mut extremes = Vec::new();

    // A caster touching its receiver: the sphere resting on the plane.
    let mut contact = base();
    contact.objects[0].transform = DMat4::from_translation(DVec3::Y * 0.5) * DMat4::from_scale(DVec3::splat(0.5));
    extremes.push(("contact", contact));

    // A tiny caster far above a large receiver: its shadow a few texels of a map fitted to
    // the whole plane.
    let mut tiny = base();
    tiny.objects[0].transform =
        DMat4::from_translation(DVec3::new(0.0, 3.0, 0.0)) * DMat4::from_scale(DVec3::splat(0.03));
    tiny.objects[1].transform = DMat4::from_scale(DVec3::new(20.0, 1.0, 20.0));
    extremes.push(("tiny caster, large receiver", tiny));

    // A large receiver seen in part, from above: the distant light's map narrowed to what the
    // camera sees of it (src/scene/shadows.rs tests that it is finer and covers the view).
    let mut part = base();
    part.objects[1].transform = DMat4::from_scale(DVec3::new(50.0, 1.0, 50.0));
    part.camera = ashade::scene::Camera::look_at(DVec3::new(0.0, 4.0, 2.0), DVec3::new(0.0, 0.4, 0.0));
    extremes.push(("large receiver seen in part", part));

    // A point light inside the scene's bounds, beside the sphere and below its top.
    let mut inside = base();
    inside.lights = vec![Light::Point {
        position: DVec3::new(0.75, 1.0, 0.2),
        color: [0.8; 3],
        falloff: Falloff::None,
    }];
    extremes.push(("light inside the bounds", inside));

    // An infinite far plane.
    let mut infinite = base();
    infinite.camera.far = f64::INFINITY;
    extremes.push(("infinite far plane", infinite));

    // Everything 1e7 from the origin.
    let mut far = base();
    let offset = DVec3::splat(1e7);
    far.camera.eye += offset;
    far.camera.target += offset;
    for o in &mut far.objects {
        o.transform = DMat4::from_translation(offset) * o.transform;
    }
    extremes.push(("translated by 1e7", far));

    // Two lights casting at once: the distant light's one view and a point light's six.
    let mut two = base();
    two.lights.push(Light::Point {
        position: DVec3::new(-1.0, 2.5, 0.8),
        color: [0.4; 3],
        falloff: Falloff::None,
    });
    extremes.push(("two casting lights", two));

    for (what, s) in &extremes {
        let detail = matches(&mut r, what, s);
        println!("{what}: {detail}");
        assert!(in_shadow(&detail) > 0, "{what}: no exact shadow at all: {detail}");
    }
    assert_clean(r);
}

#[test]
fn a_turntable_keeps_its_maps_and_each_frame_is_the_freshly_prepared_ones() {
    // The camera orbits a static scene under a fixed light: the maps are drawn on the first
    // frame only, and every frame has the bytes of the same view prepared anew. A caster
    // that moves, the camera still, draws them again (and its frame differs by its shadow).
    let mut r = renderer();
    for case in [ShadowCase::Directional, ShadowCase::Point] {
        let base = scene(case, Preset::BlinnPhong, shadows(512, 3)).unwrap();
        let mut p = r.prepare(&base).unwrap();
        let mut frames = Vec::new();
        let mut drawn = Vec::new();
        for k in 0..4 {
            let mut s = base.clone();
            s.camera = base.camera.orbit(k.min(2), 8);
            if k == 3 {
                s.objects[0].transform = DMat4::from_translation(DVec3::new(0.3, 0.0, 0.1)) * s.objects[0].transform;
            }
            r.update(&mut p, &s).unwrap();
            let before = r.device().shadow_passes();
            let kept = r.draw(&p).unwrap().to_rgb8();
            drawn.push(r.device().shadow_passes() - before);
            let again = r.prepare(&s).unwrap();
            let fresh = r.draw(&again).unwrap().to_rgb8();
            assert!(kept == fresh, "{case:?} frame {k}: the kept maps draw other bytes");
            frames.push(kept);
        }
        assert_eq!(drawn, [1, 0, 0, 1], "{case:?}: frames that drew their maps");
        assert!(
            frames[3] != frames[2],
            "{case:?}: the moved caster's frame should differ"
        );
    }
    assert_clean(r);
}
