//! glTF animations of node transforms: translation, rotation and scale channels with LINEAR
//! (rotations by slerp), STEP and CUBICSPLINE interpolation, sampled at a time in seconds.
//! [`crate::Scene::at_frame`] samples the scene's animation at frame / fps and recomputes each
//! object's transform down its node path. Morph target weights are not applied (the rest
//! shape is drawn, with a warning).

use glam::{DMat4, DQuat, DVec3, DVec4};

use super::accessor::read_floats_any;
use super::{located, Source};
use crate::Result;

/// A node's own transform: a matrix, or translation, rotation and scale (which channels
/// animate).
#[derive(Clone, Copy, Debug)]
pub(super) enum Local {
    Matrix(DMat4),
    Trs(DVec3, DQuat, DVec3),
}

impl Local {
    pub(super) fn of(node: &gltf::Node) -> Local {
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

    pub(super) fn matrix(self) -> DMat4 {
        match self {
            Local::Matrix(m) => m,
            Local::Trs(t, r, s) => DMat4::from_scale_rotation_translation(s, r, t),
        }
    }
}

/// What a channel animates.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Path {
    Translation,
    Rotation,
    Scale,
}

/// One channel: its node, property, interpolation and keys (CUBICSPLINE's values in triples:
/// in-tangent, value, out-tangent).
#[derive(Clone, Debug)]
struct Channel {
    node: usize,
    path: Path,
    interpolation: gltf::animation::Interpolation,
    times: Vec<f64>,
    values: Vec<DVec4>,
}

/// One glTF animation, with what it needs to place the scene's objects at any time.
#[derive(Clone, Debug)]
pub struct Animation {
    /// The animation's name (or `animation K`).
    pub name: String,
    /// The time of its last key, seconds.
    pub duration: f64,
    /// Per node, its rest transform.
    pub(super) rest: Vec<Local>,
    channels: Vec<Channel>,
    /// Per object of the scene, in order: the nodes from the root down to its own.
    pub(super) paths: Vec<Vec<usize>>,
}

impl Animation {
    /// Reads animation `a` of the document; `paths` are the scene's objects' node paths.
    pub(super) fn read(
        src: &Source,
        a: &gltf::Animation,
        rest: Vec<Local>,
        paths: Vec<Vec<usize>>,
    ) -> Result<(Animation, bool)> {
        use gltf::animation::Property;
        let mut channels = Vec::new();
        let mut morphs = false;
        for (k, c) in a.channels().enumerate() {
            let at = format!("animations[{}].channels[{k}]", a.index());
            let path = match c.target().property() {
                Property::Translation => Path::Translation,
                Property::Rotation => Path::Rotation,
                Property::Scale => Path::Scale,
                Property::MorphTargetWeights => {
                    morphs = true;
                    continue;
                }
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
            let width = if path == Path::Rotation { 4 } else { 3 };
            let values: Vec<DVec4> = read_floats_any(src, &s.output(), &format!("{at}.sampler.output"), width)?
                .into_iter()
                .map(|v| DVec4::new(v[0], v[1], v[2], v.get(3).copied().unwrap_or(0.0)))
                .collect();
            let interpolation = s.interpolation();
            let per_key = if interpolation == gltf::animation::Interpolation::CubicSpline {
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
                path,
                interpolation,
                times,
                values,
            });
        }
        let duration = channels
            .iter()
            .filter_map(|c| c.times.last())
            .fold(0.0, |a: f64, &b| a.max(b));
        let name = a
            .name()
            .map_or_else(|| format!("animation {}", a.index()), str::to_string);
        Ok((
            Animation {
                name,
                duration,
                rest,
                channels,
                paths,
            },
            morphs,
        ))
    }

    /// The world transform of each of the scene's objects at time `t` seconds.
    pub fn transforms_at(&self, t: f64) -> Vec<DMat4> {
        let mut local = self.rest.clone();
        for c in &self.channels {
            let v = c.sample(t);
            let Local::Trs(tr, r, s) = local[c.node] else {
                continue;
            };
            local[c.node] = match c.path {
                Path::Translation => Local::Trs(v.truncate(), r, s),
                Path::Rotation => Local::Trs(tr, DQuat::from_vec4(v).normalize(), s),
                Path::Scale => Local::Trs(tr, r, v.truncate()),
            };
        }
        self.paths
            .iter()
            .map(|path| path.iter().fold(DMat4::IDENTITY, |m, &n| m * local[n].matrix()))
            .collect()
    }
}

impl Channel {
    /// The channel's value at `t`, held at the first and last keys outside them.
    fn sample(&self, t: f64) -> DVec4 {
        use gltf::animation::Interpolation as I;
        let cubic = self.interpolation == I::CubicSpline;
        let value = |k: usize| if cubic { self.values[3 * k + 1] } else { self.values[k] };
        let last = self.times.len() - 1;
        if t <= self.times[0] {
            return value(0);
        }
        if t >= self.times[last] {
            return value(last);
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let dt = self.times[k + 1] - self.times[k];
        let u = if dt > 0.0 { (t - self.times[k]) / dt } else { 0.0 };
        match self.interpolation {
            I::Step => value(k),
            I::Linear if self.path == Path::Rotation => {
                let (a, b) = (DQuat::from_vec4(value(k)), DQuat::from_vec4(value(k + 1)));
                DVec4::from(a.normalize().slerp(b.normalize(), u))
            }
            I::Linear => value(k).lerp(value(k + 1), u),
            I::CubicSpline => {
                let (p0, m0) = (value(k), self.values[3 * k + 2] * dt);
                let (p1, m1) = (value(k + 1), self.values[3 * (k + 1)] * dt);
                let (u2, u3) = (u * u, u * u * u);
                p0 * (2.0 * u3 - 3.0 * u2 + 1.0)
                    + m0 * (u3 - 2.0 * u2 + u)
                    + p1 * (-2.0 * u3 + 3.0 * u2)
                    + m1 * (u3 - u2)
            }
        }
    }
}
