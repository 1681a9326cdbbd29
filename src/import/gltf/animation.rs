//! glTF animations read into ashade's own [`Animation`]: translation, rotation, scale and
//! morph target weight channels, LINEAR, STEP and CUBICSPLINE.

use glam::{DMat4, DQuat, DVec3, DVec4};

use super::accessor::read_floats_any;
use super::{located, Source};
use crate::mesh::MAX_MORPH_TARGETS;
use crate::scene::animation::{Animation, Channel, Interpolation, Local, Property};
use crate::Result;

/// A node's own transform, as the file gives it.
pub(super) fn local_of(node: &gltf::Node) -> Local {
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            Local::Matrix(DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from))))
        }
        gltf::scene::Transform::Decomposed {
            translation: t,
            rotation: r,
            scale: s,
        } => Local::Trs(
            DVec3::from_array(t.map(f64::from)),
            DQuat::from_array(r.map(f64::from)).normalize(),
            DVec3::from_array(s.map(f64::from)),
        ),
    }
}

/// Reads animation `a` of the document; `paths` are the scene's objects' node paths.
pub(super) fn read(src: &Source, a: &gltf::Animation, rest: Vec<Local>, paths: Vec<Vec<usize>>) -> Result<Animation> {
    use gltf::animation::Property as P;
    let mut channels = Vec::new();
    for (k, c) in a.channels().enumerate() {
        let at = format!("animations[{}].channels[{k}]", a.index());
        // A weights key holds one value per target of the node's mesh.
        let targets = (c.target().node().mesh().iter())
            .flat_map(|m| m.primitives().map(|p| p.morph_targets().len()))
            .max()
            .unwrap_or(0);
        let path = match c.target().property() {
            P::Translation => Property::Translation,
            P::Rotation => Property::Rotation,
            P::Scale => Property::Scale,
            // More targets than the GPU moves: the default weights are drawn (and noted).
            P::MorphTargetWeights if (1..=MAX_MORPH_TARGETS).contains(&targets) => Property::Weights,
            P::MorphTargetWeights => continue,
        };
        let s = c.sampler();
        let times: Vec<f64> = read_floats_any(src, &s.input(), &format!("{at}.sampler.input"), 1)?
            .into_iter()
            .map(|v| v[0])
            .collect();
        if times.windows(2).any(|w| w[1] < w[0]) {
            return Err(located(
                src.path,
                &format!("{at}.sampler.input"),
                "key times must not decrease",
            ));
        }
        let output = format!("{at}.sampler.output");
        let values: Vec<DVec4> = match path {
            // Scalars, `targets` a key: each key's weights in xyzw, zero past the targets.
            Property::Weights => read_floats_any(src, &s.output(), &output, 1)?
                .chunks(targets)
                .map(|w| DVec4::from_array(std::array::from_fn(|c| w.get(c).map_or(0.0, |v| v[0]))))
                .collect(),
            _ => {
                let width = if path == Property::Rotation { 4 } else { 3 };
                (read_floats_any(src, &s.output(), &output, width)?.into_iter())
                    .map(|v| DVec4::new(v[0], v[1], v[2], v.get(3).copied().unwrap_or(0.0)))
                    .collect()
            }
        };
        if path == Property::Weights && s.output().count() % targets != 0 {
            let what = format!(
                "{} weights is not a whole number of keys of {targets} targets",
                s.output().count()
            );
            return Err(located(src.path, &output, what));
        }
        let interpolation = match s.interpolation() {
            gltf::animation::Interpolation::Linear => Interpolation::Linear,
            gltf::animation::Interpolation::Step => Interpolation::Step,
            gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
        };
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if times.is_empty() || values.len() != per_key * times.len() {
            return Err(located(
                src.path,
                &format!("{at}.sampler.output"),
                format!("{} values for {} keys", values.len(), times.len()),
            ));
        }
        channels.push(Channel {
            node: c.target().node().index(),
            property: path,
            interpolation,
            times,
            values,
        });
    }
    let name = a
        .name()
        .map_or_else(|| format!("animation {}", a.index()), str::to_string);
    Ok(Animation::new(name, rest, channels, paths))
}
