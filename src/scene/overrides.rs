//! What the command line may change in a scene, applied in one place and one order.

use super::Scene;
use crate::shading::{Interpolation, Model, Preset};
use crate::Result;

/// Changes to a loaded scene; `None` (or `false`) keeps the scene's own value. With the
/// `clap` feature it is also the command line's group of those flags (`ashade render`
/// flattens it), so each is declared once, here.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct Overrides {
    /// Output size as WIDTHxHEIGHT (default: the scene's, 512x512 for OBJ files).
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse_size, value_name = "WxH"))]
    pub size: Option<(u32, u32)>,
    /// Shading preset for every object (default: the scene's; flat for OBJ files).
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub mode: Option<Preset>,
    /// Where lighting is evaluated, overriding the mode's.
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub interpolation: Option<Interpolation>,
    /// Lighting model, overriding the mode's.
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub model: Option<Model>,
    /// Draw silhouette edges ((e·n0)(e·n1) <= 0) over any mode.
    #[cfg_attr(feature = "clap", arg(long, conflicts_with = "no_silhouettes"))]
    pub silhouettes: bool,
    /// Silhouette line width in pixels (turns them on).
    #[cfg_attr(feature = "clap", arg(long, value_name = "PX"))]
    pub silhouette_width: Option<f32>,
    /// Draw no silhouette edges, even in gooch mode (wins over the two above).
    #[cfg_attr(feature = "clap", arg(long))]
    pub no_silhouettes: bool,
    /// Background colour as R,G,B in [0, 1] (default: the scene's; black).
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse_rgb, value_name = "R,G,B"))]
    pub background: Option<[f32; 3]>,
    /// Stacks of every procedural sphere (slices are twice this) and segments of every torus;
    /// `auto`: the fewest that the error model predicts within the default budget
    /// (RMSE 0.006; see docs/bench/error-model.md).
    #[cfg_attr(feature = "clap", arg(long, value_name = "N|auto", value_parser = parse_tessellation))]
    pub tessellation: Option<Tessellation>,
    /// Encode the output as sRGB; off by default, so pixels hold round(255 clamp(c, 0, 1)).
    #[cfg_attr(feature = "clap", arg(long))]
    pub srgb: bool,
    /// Samples per pixel (MSAA): 1, 2, 4 or 8, as the device allows.
    #[cfg_attr(feature = "clap", arg(long, value_name = "N"))]
    pub samples: Option<u32>,
    /// With --samples above 1: shade every sample, not every pixel (the device's
    /// sampleRateShading), so a minified texture or a sharp highlight is smoothed too, not
    /// only the edges; costs a fragment shader run per sample.
    #[cfg_attr(feature = "clap", arg(long, conflicts_with = "max_error"))]
    pub sample_shading: bool,
    /// Multiply every light's c_l by 2^EV (a glTF light's c_l is its colour times its
    /// intensity in lux or candela; see docs/gltf.md).
    #[cfg_attr(feature = "clap", arg(long, value_name = "EV", allow_hyphen_values = true))]
    pub exposure: Option<f64>,
    /// Shadow maps: every light casts, unless the scene file says which (`cast_shadows`); see
    /// docs/shadows.md.
    #[cfg_attr(feature = "clap", arg(long))]
    pub shadows: bool,
    /// Texels along a side of each shadow map (default 2048; turns shadows on).
    #[cfg_attr(feature = "clap", arg(long, value_name = "N"))]
    pub shadow_map: Option<u32>,
    /// PCF taps along a side of the shadow filter: 1 (the 2x2 hardware compare alone), 3
    /// (the default), 5, 7 or 9 (turns shadows on).
    #[cfg_attr(feature = "clap", arg(long, value_name = "K"))]
    pub shadow_kernel: Option<u32>,
}

/// A fixed tessellation, or one chosen by the error budget.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tessellation {
    /// This many stacks (sphere) or segments (torus).
    Stacks(u32),
    /// The fewest within the budget (see [`crate::budget::Budget`]); applying it changes
    /// nothing, the budget does.
    Auto,
}

/// `N` stacks or `auto`.
pub fn parse_tessellation(s: &str) -> std::result::Result<Tessellation, String> {
    if s == "auto" {
        return Ok(Tessellation::Auto);
    }
    s.parse()
        .map(Tessellation::Stacks)
        .map_err(|_| format!("{s:?} is neither a number of stacks nor `auto`"))
}

/// `WIDTHxHEIGHT`, each at least 1.
pub fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?} is not WIDTHxHEIGHT"))?;
    let n = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("{v:?} in {s:?} is not a whole number of pixels"))
    };
    let (w, h) = (n(w)?, n(h)?);
    if w == 0 || h == 0 {
        return Err(format!("{s:?}: width and height must be at least 1"));
    }
    Ok((w, h))
}

/// `R,G,B`, each in [0, 1].
pub fn parse_rgb(s: &str) -> std::result::Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("{s:?} is not R,G,B"));
    }
    let mut c = [0.0f32; 3];
    for (k, p) in parts.iter().enumerate() {
        let v: f32 = p
            .trim()
            .parse()
            .map_err(|_| format!("{p:?} in {s:?} is not a number"))?;
        if !(0.0..=1.0).contains(&v) {
            return Err(format!("{v} in {s:?} is outside [0, 1]"));
        }
        c[k] = v;
    }
    Ok(c)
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
            self.note_unapplied();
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
        if let Some(Tessellation::Stacks(n)) = o.tessellation {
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
        if o.shadows || o.shadow_map.is_some() || o.shadow_kernel.is_some() {
            let mut s = self.shadows.unwrap_or_default();
            s.resolution = o.shadow_map.unwrap_or(s.resolution);
            s.kernel = o.shadow_kernel.unwrap_or(s.kernel);
            self.shadows = Some(s);
            self.note_unapplied();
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
            tessellation: Some(Tessellation::Stacks(16)),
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
                tessellation: Some(Tessellation::Stacks(1)),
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
