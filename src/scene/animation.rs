//! Animations of node transforms and morph weights, as ashade holds them whatever file they
//! came from: translation, rotation, scale and weights channels with linear (rotations by
//! slerp), step and cubic spline interpolation, sampled at a time in seconds.
//! [`crate::Scene::at_frame`] samples the scene's animation at frame / fps and recomputes each
//! object's transform down its node path, each skinned object's joint matrices down its
//! joints' paths ([`Skin`]), and each morphed object's weights.

use std::sync::Arc;

use glam::{DMat4, DQuat, DVec3, DVec4};

/// A node's own transform: a matrix, or translation, rotation and scale (which channels
/// animate).
#[derive(Clone, Copy, Debug)]
pub enum Local {
    /// A matrix, which no channel animates.
    Matrix(DMat4),
    /// Translation, rotation and scale.
    Trs(DVec3, DQuat, DVec3),
}

impl Local {
    /// The transform as a matrix.
    pub fn matrix(self) -> DMat4 {
        match self {
            Local::Matrix(m) => m,
            Local::Trs(t, r, s) => DMat4::from_scale_rotation_translation(s, r, t),
        }
    }
}

/// What a channel animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Property {
    /// The node's translation.
    Translation,
    /// Its rotation, a quaternion (x, y, z, w).
    Rotation,
    /// Its scale.
    Scale,
    /// Its mesh's morph target weights, up to [`crate::mesh::MAX_MORPH_TARGETS`] (x, y, z, w).
    Weights,
}

/// How a channel's values go from one key to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Straight lines (a rotation's by slerp).
    Linear,
    /// Each key held until the next.
    Step,
    /// Hermite splines: three values a key, in-tangent, value, out-tangent.
    CubicSpline,
}

/// One channel: its node, property, interpolation and keys (a cubic spline's values in
/// triples: in-tangent, value, out-tangent).
#[derive(Clone, Debug)]
pub struct Channel {
    /// The node it animates.
    pub node: usize,
    /// What of the node.
    pub property: Property,
    /// Between keys.
    pub interpolation: Interpolation,
    /// Key times, seconds, not decreasing.
    pub times: Vec<f64>,
    /// Values, one a key (three with a cubic spline); a vector in xyz, a rotation or weights
    /// in xyzw.
    pub values: Vec<DVec4>,
}

/// One animation, with what it needs to place the scene's objects at any time.
#[derive(Clone, Debug)]
pub struct Animation {
    /// The animation's name (or `animation K`).
    pub name: String,
    /// The time of its last key, seconds.
    pub duration: f64,
    /// Per node, its rest transform.
    pub rest: Vec<Local>,
    /// Its channels.
    pub channels: Vec<Channel>,
    /// Per object of the scene, in order: the nodes from the root down to its own.
    pub paths: Vec<Vec<usize>>,
}

impl Animation {
    /// The animation `name` of `channels` over nodes at rest as `rest`, the scene's objects
    /// placed by `paths`; it lasts until its last key.
    pub fn new(name: String, rest: Vec<Local>, channels: Vec<Channel>, paths: Vec<Vec<usize>>) -> Animation {
        let duration = channels
            .iter()
            .filter_map(|c| c.times.last())
            .fold(0.0, |a: f64, &b| a.max(b));
        Animation {
            name,
            duration,
            rest,
            channels,
            paths,
        }
    }

    /// The world transform of each of the scene's objects at time `t` seconds.
    pub fn transforms_at(&self, t: f64) -> Vec<DMat4> {
        self.transforms_of(&self.locals_at(t))
    }

    /// The world transform of each of the scene's objects with the nodes placed by `local`.
    pub fn transforms_of(&self, local: &[Local]) -> Vec<DMat4> {
        self.paths.iter().map(|path| world(path, local)).collect()
    }

    /// The morph target weights of object `k` at time `t` seconds, where a channel animates
    /// its node's.
    pub fn weights_at(&self, t: f64, k: usize) -> Option<[f32; crate::mesh::MAX_MORPH_TARGETS]> {
        let node = *self.paths.get(k)?.last()?;
        let c = (self.channels.iter()).find(|c| c.property == Property::Weights && c.node == node)?;
        Some(c.sample(t).as_vec4().to_array())
    }

    /// Each node's own transform at time `t` seconds.
    pub fn locals_at(&self, t: f64) -> Vec<Local> {
        let mut local = self.rest.clone();
        for c in &self.channels {
            let v = c.sample(t);
            let Local::Trs(tr, r, s) = local[c.node] else {
                continue;
            };
            local[c.node] = match c.property {
                Property::Translation => Local::Trs(v.truncate(), r, s),
                Property::Rotation => Local::Trs(tr, DQuat::from_vec4(v).normalize(), s),
                Property::Scale => Local::Trs(tr, r, v.truncate()),
                Property::Weights => continue,
            };
        }
        local
    }
}

/// The world transform at the end of `path` (node indices from a root down) of nodes placed
/// by `local`.
fn world(path: &[usize], local: &[Local]) -> DMat4 {
    path.iter().fold(DMat4::IDENTITY, |m, &n| m * local[n].matrix())
}

/// A skin: the joints that move a skinned mesh's vertices, each as the nodes from a root down
/// to it, with its inverse bind matrix (mesh space → the joint's space at bind time).
#[derive(Clone, Debug, PartialEq)]
pub struct Skin {
    /// Its name, for messages.
    pub name: String,
    /// Per joint: the node path from a root down to it.
    pub joints: Vec<Vec<usize>>,
    /// Per joint: its inverse bind matrix.
    pub inverse_bind: Vec<DMat4>,
}

impl Skin {
    /// Each joint's matrix (its world transform times its inverse bind matrix) with the
    /// nodes placed by `local`.
    pub fn matrices(&self, local: &[Local]) -> Vec<DMat4> {
        (self.joints.iter().zip(&self.inverse_bind))
            .map(|(path, ibm)| world(path, local) * *ibm)
            .collect()
    }
}

/// A skinned object's skin and its joints' matrices in the current pose (see
/// [`Skin::matrices`]), which place its vertices in world space: the object's own transform
/// then applies on top of them (a glTF file's is the identity, as its specification says).
#[derive(Clone, Debug)]
pub struct Skinning {
    /// The skin.
    pub skin: Arc<Skin>,
    /// The joint matrices this frame.
    pub matrices: Vec<DMat4>,
}

impl Channel {
    /// The channel's value at `t`, held at the first and last keys outside them.
    fn sample(&self, t: f64) -> DVec4 {
        use Interpolation as I;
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
            I::Linear if self.property == Property::Rotation => {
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
