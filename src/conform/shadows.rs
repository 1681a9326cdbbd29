//! The shadow cases: a sphere over a plane under each light kind and under a grazing light, a
//! torus over the plane shadowing itself, each against the reference's exact shadow rays
//! within the band the map's texels allow (`reference::ShadowBands`).

use std::sync::Arc;

use glam::{DMat4, DQuat, DVec3};

use crate::names::Named as _;
use crate::scene::{Falloff, Light, MeshSource, Object, Shadows};
use crate::shading::Preset;
use crate::{Result, Scene};

named! {
    /// What a shadow case lights and draws.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum ShadowCase {
        /// A sphere over a plane, one distant light.
        Directional = "directional",
        /// The same under a spot light.
        Spot = "spot",
        /// The same under a point light (six map views).
        Point = "point",
        /// The same under a distant light 85° from the plane's normal.
        Grazing = "grazing",
        /// A tilted torus over the plane under the distant light: it shadows itself.
        Torus = "torus",
    }
}

/// The angle from the plane's normal of the grazing case's light, degrees.
pub const GRAZING_DEG: f64 = 85.0;

/// The map resolution of the cases: a texel about a pixel wide on the plane, so that a map
/// one texel off shows.
pub const CASE_RESOLUTION: u32 = 64;

/// The scene of `case` in `preset`, its shadows `shadows`: a 4 × 4 plane at y = 0 and a
/// sphere of radius 0.5 (or a torus) above it, seen from above and in front, 128².
pub fn scene(case: ShadowCase, preset: Preset, shadows: Shadows) -> Result<Scene> {
    let mut s = Scene::lecture_sphere(24)?;
    s.size = (128, 128);
    s.camera = crate::scene::Camera::look_at(DVec3::new(0.0, 2.4, 4.4), DVec3::new(0.0, 0.4, 0.0));
    let plane = Object {
        transform: DMat4::from_scale(DVec3::new(2.0, 1.0, 2.0)),
        ..Object::new(Arc::new(crate::mesh::plane()), MeshSource::Plane)
    };
    let o = &mut s.objects[0];
    match case {
        ShadowCase::Torus => {
            o.source = MeshSource::Torus { segments: 24 };
            o.mesh = Arc::new(crate::mesh::torus(24)?);
            let turn = DQuat::from_rotation_x(55f64.to_radians());
            o.transform = DMat4::from_scale_rotation_translation(DVec3::splat(0.55), turn, DVec3::new(0.0, 1.0, 0.0));
        }
        _ => o.transform = DMat4::from_scale_rotation_translation(DVec3::splat(0.5), DQuat::IDENTITY, DVec3::Y * 0.9),
    }
    s.objects.push(plane);
    let toward = DVec3::new(0.4, 1.0, 0.3).normalize();
    let above = DVec3::new(1.0, 2.8, 0.7);
    s.lights = vec![match case {
        ShadowCase::Directional | ShadowCase::Torus => Light::Directional {
            direction: toward,
            color: [0.8; 3],
        },
        ShadowCase::Grazing => {
            let a = GRAZING_DEG.to_radians();
            Light::Directional {
                direction: DVec3::new(a.sin() * 0.8, a.cos(), a.sin() * 0.6),
                color: [0.8; 3],
            }
        }
        ShadowCase::Spot => Light::Spot {
            position: above,
            direction: -above.normalize(),
            inner_deg: 25.0,
            outer_deg: 35.0,
            color: [0.8; 3],
            falloff: Falloff::None,
        },
        ShadowCase::Point => Light::Point {
            position: above,
            color: [0.8; 3],
            falloff: Falloff::None,
        },
    }];
    s.set_preset(preset);
    s.set_silhouettes(None);
    s.shadows = Some(shadows);
    Ok(s)
}

/// The conformance cases: (name, case, mode).
pub fn cases() -> Vec<(String, ShadowCase, Preset)> {
    let mut out = Vec::new();
    for &case in ShadowCase::VALUES {
        let presets: &[Preset] = match case {
            ShadowCase::Directional => &[Preset::Flat, Preset::Gouraud, Preset::BlinnPhong, Preset::Gooch],
            ShadowCase::Torus => &[Preset::Phong],
            _ => &[Preset::BlinnPhong],
        };
        for &preset in presets {
            let name = format!("shadows.{}.{}.1x", crate::shading::name_of(&case), preset.name());
            out.push((name, case, preset));
        }
    }
    out
}
