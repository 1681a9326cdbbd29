//! What the command line may change in a scene, applied in one place and one order.

use super::Scene;
use crate::shading::{Interpolation, Model, Preset};
use crate::Result;

/// Changes to a loaded scene; `None` (or `false`) keeps the scene's own value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Output size.
    pub size: Option<(u32, u32)>,
    /// A shading preset for every object.
    pub mode: Option<Preset>,
    /// Where lighting is evaluated, for every object (after `mode`).
    pub interpolation: Option<Interpolation>,
    /// Which lighting model, for every object (after `mode`).
    pub model: Option<Model>,
    /// Silhouettes on for every object.
    pub silhouettes: bool,
    /// Silhouette width for every object (turns them on).
    pub silhouette_width: Option<f32>,
    /// Silhouettes off for every object (wins over the two above).
    pub no_silhouettes: bool,
    /// Clear colour.
    pub background: Option<[f32; 3]>,
    /// Stacks of every procedural sphere and segments of every torus.
    pub tessellation: Option<u32>,
    /// sRGB output.
    pub srgb: bool,
    /// MSAA samples per pixel.
    pub samples: Option<u32>,
    /// Shade once per sample.
    pub sample_shading: bool,
    /// Every light's c_l times 2^EV.
    pub exposure: Option<f64>,
}

impl Scene {
    /// Applies `o`: size, then the mode and its parts, silhouettes, background, tessellation,
    /// sRGB and samples. A tessellation out of range is an error that names it.
    pub fn apply(&mut self, o: &Overrides) -> Result<()> {
        if let Some(size) = o.size {
            self.size = size;
        }
        if let Some(mode) = o.mode {
            self.set_preset(mode);
        }
        if o.interpolation.is_some() || o.model.is_some() {
            for object in &mut self.objects {
                object.shading.interpolation = o.interpolation.unwrap_or(object.shading.interpolation);
                object.shading.model = o.model.unwrap_or(object.shading.model);
            }
        }
        if o.silhouettes || o.silhouette_width.is_some() {
            for object in &mut self.objects {
                let mut s = object.silhouettes.unwrap_or_default();
                s.width = o.silhouette_width.unwrap_or(s.width);
                object.silhouettes = Some(s);
            }
        }
        if o.no_silhouettes {
            self.set_silhouettes(None);
        }
        if let Some(bg) = o.background {
            self.background = bg;
        }
        if let Some(n) = o.tessellation {
            self.set_tessellation(n)?;
        }
        if o.srgb {
            self.output = super::OutputFormat::Srgb;
        }
        if let Some(n) = o.samples {
            self.samples = n;
        }
        self.sample_shading |= o.sample_shading;
        if let Some(ev) = o.exposure {
            if !(ev.is_finite() && ev.abs() <= 64.0) {
                return Err(crate::Error::limit("exposure", ev, "a finite EV in [-64, 64]"));
            }
            let k = 2f64.powf(ev) as f32;
            for light in &mut self.lights {
                match light {
                    super::Light::Directional { color, .. }
                    | super::Light::Point { color, .. }
                    | super::Light::Spot { color, .. } => *color = color.map(|c| c * k),
                }
            }
        }
        if o.sample_shading && self.samples <= 1 {
            self.warnings
                .push("--sample-shading does nothing at 1 sample per pixel: add --samples 4, say".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_change_only_what_they_name() {
        let base = Scene::lecture_sphere(8).unwrap();
        let mut s = base.clone();
        s.apply(&Overrides::default()).unwrap();
        assert_eq!(s.size, base.size);
        assert_eq!(s.objects[0].shading, base.objects[0].shading);
        s.apply(&Overrides {
            size: Some((64, 32)),
            mode: Some(Preset::Phong),
            model: Some(Model::BlinnPhong),
            silhouette_width: Some(3.0),
            tessellation: Some(16),
            samples: Some(4),
            ..Overrides::default()
        })
        .unwrap();
        assert_eq!(s.size, (64, 32));
        assert_eq!(s.objects[0].shading.interpolation, Interpolation::Pixel);
        assert_eq!(s.objects[0].shading.model, Model::BlinnPhong);
        assert_eq!(s.objects[0].silhouettes.map(|x| x.width), Some(3.0));
        assert_eq!(s.objects[0].mesh.triangle_count(), 4 * 16 * 15);
        assert_eq!(s.samples, 4);
        s.apply(&Overrides {
            no_silhouettes: true,
            ..Overrides::default()
        })
        .unwrap();
        assert!(s.objects[0].silhouettes.is_none());
        assert!(s
            .apply(&Overrides {
                tessellation: Some(1),
                ..Overrides::default()
            })
            .is_err());
    }

    #[test]
    fn exposure_scales_every_light_by_two_to_the_ev_and_refuses_a_non_finite_one() {
        let mut s = Scene::lecture_sphere(2).unwrap();
        let before = s.lights[0].color();
        s.apply(&Overrides {
            exposure: Some(-1.0),
            ..Overrides::default()
        })
        .unwrap();
        assert_eq!(s.lights[0].color(), before.map(|c| c * 0.5));
        let nan = Overrides {
            exposure: Some(f64::NAN),
            ..Overrides::default()
        };
        assert!(s.apply(&nan).unwrap_err().to_string().contains("exposure"));
    }
}
