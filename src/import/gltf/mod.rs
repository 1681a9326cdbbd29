//! glTF 2.0 scenes (`.gltf` with external or data-URI buffers, and `.glb`), parsed and
//! validated by the `gltf` crate, read into a [`Scene`] here.
//!
//! What is read: the default scene's node hierarchy (TRS or matrix transforms, multiplied down
//! the tree; a mirroring transform goes through the scene's usual rule), every mesh instance
//! and primitive (triangle lists, strips and fans; points and lines are skipped with one
//! warning), float and normalised-integer accessors (`KHR_mesh_quantization`) and sparse
//! accessors, each bounds-checked here before a byte is read, and the metallic-roughness
//! material mapped onto the lecture's models (docs/gltf.md). Missing normals are the averaged
//! face normals, as for OBJ (and an animated morph target's normal change is that of its
//! shape's averaged normals). A file with no camera is framed as an OBJ is.
//!
//! Errors name the file and the JSON path of what is wrong (`meshes[0].primitives[1].
//! attributes.POSITION`); URIs outside the file's folder follow the OBJ's path policy.

mod accessor;
mod animation;
mod compression;
mod material;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DMat4, DVec3};

use crate::mesh::{Displacement, Influence, Mesh, MAX_MORPH_TARGETS};
use crate::paths::PathPolicy;
use crate::scene::animation::{Skin, Skinning};
use crate::scene::{Camera, Falloff, Light, MeshSource, Object, Scene, MAX_LIGHTS};
use crate::{Error, Result};

use accessor::{read_floats, read_indices};

/// The extensions a file may require: those read here.
pub const SUPPORTED_EXTENSIONS: [&str; 7] = [
    "KHR_mesh_quantization",
    "KHR_texture_transform",
    "KHR_lights_punctual",
    "KHR_materials_unlit",
    "KHR_materials_emissive_strength",
    "EXT_meshopt_compression",
    "EXT_texture_webp",
];

/// Compressions ashade does not decode, and what makes such a file readable. A file that
/// only uses one carries a fallback (uncompressed meshes, PNG or JPEG images): that is drawn.
const CONVERT: [(&str, &str); 2] = [
    (
        "KHR_draco_mesh_compression",
        "re-encode its meshes with `gltf-transform meshopt IN OUT` (EXT_meshopt_compression, which ashade reads)",
    ),
    (
        "KHR_texture_basisu",
        "decompress its KTX2 textures with `gltf-transform ktxdecompress IN OUT` (with KTX-Software installed)",
    ),
];

/// What makes a file compressed with `ext` readable, if ashade knows.
fn convert_advice(ext: &str) -> Option<&'static str> {
    CONVERT.iter().find(|c| c.0 == ext).map(|c| c.1)
}

/// The error for `what` in `path`'s JSON at `at`.
pub(crate) fn located(path: &Path, at: &str, what: impl std::fmt::Display) -> Error {
    Error::Scene {
        path: Some(path.to_path_buf()),
        message: format!("{at}: {what}"),
    }
}

/// The document, its buffers and where it came from.
pub(crate) struct Source<'a> {
    pub path: &'a Path,
    pub policy: &'a PathPolicy,
    pub doc: &'a gltf::Document,
    pub buffers: Vec<Vec<u8>>,
    /// Per buffer view, its bytes decoded where it is compressed (`EXT_meshopt_compression`).
    pub decoded: Vec<Option<Vec<u8>>>,
}

/// Loads a `.gltf` or `.glb` as a scene lit like the canonical one; files it names resolve
/// under `policy`.
pub fn load(path: &Path, policy: &PathPolicy) -> Result<Scene> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_bytes(path, &bytes, policy)
}

/// [`load`] of a file's `bytes` already in memory; `path` names it in errors and places
/// its external URIs.
pub(crate) fn load_bytes(path: &Path, bytes: &[u8], policy: &PathPolicy) -> Result<Scene> {
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| parse_error(path, e))?;
    if let Some(ext) = document
        .extensions_required()
        .find(|e| !SUPPORTED_EXTENSIONS.contains(e))
    {
        let advice = convert_advice(ext).map(|a| format!("{a}; "));
        return Err(located(
            path,
            "extensionsRequired",
            format!(
                "{ext:?} is not supported ({}ashade reads {})",
                advice.unwrap_or_default(),
                SUPPORTED_EXTENSIONS.join(", ")
            ),
        ));
    }
    // The crate's validation, less its refusal of required extensions it does not read
    // itself: those read here pass (the others were refused above).
    {
        use gltf::json::validation::Validate as _;
        let root = document.as_json();
        // The crate's check of POSITION's bounds indexes the accessors unchecked: an index
        // past them is refused here first.
        for (m, mesh) in root.meshes.iter().enumerate() {
            for (k, p) in mesh.primitives.iter().enumerate() {
                let position = p
                    .attributes
                    .get(&gltf::json::validation::Checked::Valid(gltf::Semantic::Positions));
                if let Some(i) = position.map(|i| i.value()).filter(|&i| i >= root.accessors.len()) {
                    let at = format!("meshes[{m}].primitives[{k}].attributes.POSITION");
                    return Err(located(path, &at, format!("accessor {i} does not exist")));
                }
            }
        }
        let mut first: Option<(String, String)> = None;
        root.validate(root, gltf::json::Path::new, &mut |at, what| {
            let at = at().to_string();
            // An accessor without a view reads as zeros (the specification's §5.1.2), which
            // the crate takes for missing data.
            let zeros = at.starts_with("accessors[")
                && at.ends_with("].bufferView")
                && what == gltf::json::validation::Error::Missing;
            if first.is_none() && !at.starts_with("extensionsRequired") && !zeros {
                first = Some((at, what.to_string()));
            }
        });
        if let Some((at, what)) = first {
            return Err(located(path, &at, what));
        }
    }
    let buffers = document
        .buffers()
        .map(|b| load_buffer(path, policy, &b, blob.as_deref()))
        .collect::<Result<Vec<_>>>()?;
    let decoded = compression::decode_views(path, &document, &buffers)?;
    let src = Source {
        path,
        policy,
        doc: &document,
        buffers,
        decoded,
    };
    let mut scene = Scene::default();
    for (ext, _) in CONVERT.iter().filter(|c| document.extensions_used().any(|e| e == c.0)) {
        scene.warnings.push(format!(
            "{}: {ext} is used but not decoded: its fallback is drawn",
            path.display()
        ));
    }
    let rest: Vec<crate::scene::animation::Local> = document.nodes().map(|n| animation::local_of(&n)).collect();
    let mut parents = vec![None; document.nodes().len()];
    for n in document.nodes() {
        for c in n.children() {
            parents[c.index()] = Some(n.index());
        }
    }
    let mut skins: std::collections::HashMap<usize, Option<Arc<Skin>>> = Default::default();
    // The nodes whose morph weights an animation moves.
    let weight_channels: std::collections::HashSet<usize> = (document.animations())
        .flat_map(|a| a.channels().collect::<Vec<_>>())
        .filter(|c| c.target().property() == gltf::animation::Property::MorphTargetWeights)
        .map(|c| c.target().node().index())
        .collect();
    // Each mesh read once per set of morph weights its nodes give it.
    let mut meshes: std::collections::HashMap<(usize, Vec<u32>, bool), Vec<PrimitiveMesh>> = Default::default();
    let mut skipped = Vec::new();
    let mut notes = Vec::new();
    let roots: Vec<gltf::Node> = match document.default_scene().or_else(|| document.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => document.nodes().collect(),
    };
    // Cameras, lights and objects, each in node order: the traversal's (see the stack).
    let mut cameras: Vec<(String, Camera)> = Vec::new();
    let mut lights: Vec<Light> = Vec::new();
    // Per object, the nodes from its root down (for animations).
    let mut paths: Vec<Vec<usize>> = Vec::new();
    // A node has one parent at most, so reaching one twice means a cycle (or two parents).
    let mut reached = vec![false; document.nodes().len()];
    // Node order: depth first, each node before its children, siblings in the order they are
    // listed (the stack holds them reversed). Objects (and so ids), cameras and lights.
    let mut stack: Vec<(gltf::Node, DMat4, Vec<usize>)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, DMat4::IDENTITY, Vec::new()))
        .collect();
    while let Some((node, parent, mut path_to)) = stack.pop() {
        if std::mem::replace(&mut reached[node.index()], true) {
            return Err(located(
                path,
                &format!("nodes[{}]", node.index()),
                "reached twice: the node graph has a cycle, or a node two parents",
            ));
        }
        path_to.push(node.index());
        let world = parent * animation::local_of(&node).matrix();
        if !world.is_finite() {
            return Err(located(
                path,
                &format!("nodes[{}]", node.index()),
                "a non-finite transform",
            ));
        }
        if let Some(c) = node.camera() {
            cameras.push(camera(path, &c, world)?);
        }
        if let Some(l) = node.light() {
            let at = format!("extensions.KHR_lights_punctual.lights[{}]", l.index());
            let light = light(&l, world);
            light.validate().map_err(|e| located(path, &at, e))?;
            lights.push(light);
        }
        if let Some(m) = node.mesh() {
            // The node's morph weights, else the mesh's, else none (and none where no
            // primitive has targets, so a mesh is read once whatever its nodes say).
            let targets = m.primitives().map(|p| p.morph_targets().len()).max().unwrap_or(0);
            let weights: Vec<f32> = match targets > 0 {
                true => node.weights().or(m.weights()).unwrap_or(&[]).to_vec(),
                false => Vec::new(),
            };
            // Animated weights move the vertices on the GPU, up to MAX_MORPH_TARGETS targets.
            let animated = targets > 0 && weight_channels.contains(&node.index());
            if animated && targets > MAX_MORPH_TARGETS {
                notes.push(format!(
                    "animated morph weights of more than {MAX_MORPH_TARGETS} targets are not applied (the default weights are drawn) at meshes[{}]",
                    m.index()
                ));
            }
            let animated = animated && targets <= MAX_MORPH_TARGETS;
            // Read once per set of weights, and once with the targets kept where they move.
            let skin = match node.skin() {
                Some(s) => match skins.get(&s.index()) {
                    Some(k) => k.clone(),
                    None => skins
                        .entry(s.index())
                        .or_insert(read_skin(&src, &s, &parents, &mut notes)?)
                        .clone(),
                },
                None => None,
            };
            // Joints and weights are read only for a node that skins the mesh.
            let key = match animated {
                true => (m.index(), vec![u32::MAX], skin.is_some()),
                false => (m.index(), weights.iter().map(|w| w.to_bits()).collect(), skin.is_some()),
            };
            if !meshes.contains_key(&key) {
                let read = read_mesh(&src, &m, (&weights, animated), skin.is_some(), &mut skipped, &mut notes)?;
                meshes.insert(key.clone(), read);
            }
            let morph = animated.then(|| std::array::from_fn(|k| weights.get(k).copied().unwrap_or(0.0)));
            for p in meshes.get(&key).into_iter().flatten() {
                paths.push(path_to.clone());
                let mut object = Object {
                    transform: world,
                    morph: p.mesh.morphs.as_ref().and(morph),
                    material: p.material.clone(),
                    shading: p.shading,
                    double_sided: p.double_sided.then_some(true),
                    ..Object::new(p.mesh.clone(), MeshSource::File(path.to_path_buf()))
                };
                match (&skin, &p.mesh.skin) {
                    (Some(skin), Some(_)) => {
                        let used = p.mesh.joints_used();
                        if used > skin.joints.len() {
                            let at = format!("meshes[{}].primitives[{}].attributes.JOINTS_0", m.index(), p.index);
                            let what = format!("joint {} is past the {} joints of {}", used - 1, skin.joints.len(), skin.name);
                            return Err(located(path, &at, what));
                        }
                        // The joints place a skinned mesh: its node's transform is not used.
                        object.transform = DMat4::IDENTITY;
                        object.skin = Some(Skinning {
                            matrices: skin.matrices(&rest),
                            skin: skin.clone(),
                        });
                    }
                    (Some(_), None) => notes.push(format!(
                        "a skinned node's primitive without JOINTS_0 and WEIGHTS_0 is drawn rigid at meshes[{}].primitives[{}]",
                        m.index(),
                        p.index
                    )),
                    _ => {}
                }
                scene.objects.push(object);
            }
        }
        let children: Vec<gltf::Node> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world, path_to.clone())));
    }
    if !skipped.is_empty() {
        scene.warnings.push(format!(
            "{}: {} skipped (points and lines are not drawn)",
            path.display(),
            skipped.join(", ")
        ));
    }
    // One warning per kind of thing not drawn, naming the first primitive that has it.
    let mut said = std::collections::HashSet::new();
    for note in notes {
        let (what, at) = note.split_once(" at ").unwrap_or((note.as_str(), ""));
        if said.insert(what.to_string()) {
            scene
                .warnings
                .push(format!("{}: {what} (first at {at})", path.display()));
        }
    }
    if scene.objects.is_empty() {
        return Err(located(
            path,
            "scenes",
            "nothing to render: no triangles in the scene's nodes",
        ));
    }
    scene.frame_all();
    for a in document.animations() {
        scene
            .animations
            .push(Arc::new(animation::read(&src, &a, rest.clone(), paths.clone())?));
    }
    scene.animation = scene.animations.first().cloned();
    // The first camera views the scene.
    scene.cameras = cameras;
    if let Some((_, c)) = scene.cameras.first() {
        scene.camera = *c;
    }
    // The file's lights replace the canonical scene's; the ambient term stays.
    if lights.len() > MAX_LIGHTS {
        scene.warnings.push(format!(
            "{}: {} lights are placed; the first {MAX_LIGHTS} in node order are drawn",
            path.display(),
            lights.len()
        ));
    }
    if !lights.is_empty() {
        scene.lights = lights.into_iter().take(MAX_LIGHTS).collect();
    }
    scene.validate()?;
    Ok(scene)
}

/// A glTF camera seen from its node's world transform `world`: it looks down the node's −Z
/// with +Y up. Perspective: `yfov` is in radians and an absent `zfar` is an infinite far
/// plane. Orthographic: `ymag` is half the view's height. The output's aspect ratio is used
/// whatever `aspectRatio` or `xmag` says.
fn camera(path: &Path, c: &gltf::Camera, world: DMat4) -> Result<(String, Camera)> {
    let at = format!("cameras[{}]", c.index());
    let name = c.name().map_or_else(|| format!("camera {}", c.index()), str::to_string);
    let (fov_y, ortho, near, far) = match c.projection() {
        gltf::camera::Projection::Perspective(p) => (p.yfov() as f64, None, p.znear(), p.zfar()),
        gltf::camera::Projection::Orthographic(o) => (1.0, Some(o.ymag() as f64), o.znear(), Some(o.zfar())),
    };
    let eye = world.transform_point3(DVec3::ZERO);
    let forward = world.transform_vector3(-DVec3::Z).normalize_or_zero();
    let camera = Camera {
        eye,
        target: eye + forward,
        up: world.transform_vector3(DVec3::Y),
        fov_y_deg: fov_y.to_degrees(),
        ortho,
        intrinsics: None,
        near: near as f64,
        far: far.map_or(f64::INFINITY, |f| f as f64),
    };
    camera.validate().map_err(|e| located(path, &at, e))?;
    Ok((name, camera))
}

/// A KHR_lights_punctual light placed by its node's world transform `world`: it shines down
/// the node's −Z. c_l is its linear colour times its intensity (lux for a directional light,
/// candela for point and spot lights, whose c_l then falls off as 1/d², windowed by `range`).
fn light(l: &gltf::khr_lights_punctual::Light, world: DMat4) -> Light {
    use gltf::khr_lights_punctual::Kind;
    let color = l.color().map(|c| c * l.intensity());
    let position = world.transform_point3(DVec3::ZERO);
    let shines = world.transform_vector3(-DVec3::Z).normalize_or_zero();
    let falloff = Falloff::InverseSquare {
        range: l.range().map(f64::from),
    };
    match l.kind() {
        Kind::Directional => Light::Directional {
            direction: -shines,
            color,
        },
        Kind::Point => Light::Point {
            position,
            color,
            falloff,
        },
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => Light::Spot {
            position,
            direction: shines,
            inner_deg: (inner_cone_angle as f64).to_degrees(),
            // f32 rounds π/2 up: the widest cone the extension allows.
            outer_deg: (outer_cone_angle as f64).to_degrees().min(90.0),
            color,
            falloff,
        },
    }
}

/// One primitive, read once however many nodes instance its mesh.
#[derive(Clone)]
struct PrimitiveMesh {
    /// Its index in the mesh's primitives.
    index: usize,
    mesh: Arc<Mesh>,
    material: crate::scene::Material,
    shading: crate::shading::Shading,
    double_sided: bool,
}

/// The triangle primitives of mesh `m`; the others' JSON paths go to `skipped`.
/// What is read but not drawn (alpha modes, sampler modes) goes to `notes`.
fn read_mesh(
    src: &Source,
    m: &gltf::Mesh,
    (weights, animated): (&[f32], bool),
    skinned: bool,
    skipped: &mut Vec<String>,
    notes: &mut Vec<String>,
) -> Result<Vec<PrimitiveMesh>> {
    use gltf::mesh::Mode;
    let mut out = Vec::new();
    for p in m.primitives() {
        let at = format!("meshes[{}].primitives[{}]", m.index(), p.index());
        let mode = p.mode();
        if matches!(mode, Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip) {
            skipped.push(at);
            continue;
        }
        let attr = |name: &str| format!("{at}.attributes.{name}");
        let position = p
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| located(src.path, &attr("POSITION"), "missing"))?;
        // A Draco primitive's fallback is its accessors' own data: without a view they hold
        // nothing but the compressed stream, which is not decoded here.
        if p.extension_value("KHR_draco_mesh_compression").is_some() && position.view().is_none() {
            let advice = convert_advice("KHR_draco_mesh_compression").unwrap_or_default();
            return Err(located(
                src.path,
                &at,
                format!("KHR_draco_mesh_compression with no uncompressed fallback: {advice}"),
            ));
        }
        let mut positions = read_floats::<3>(src, &position, &attr("POSITION"))?;
        let n = positions.len();
        let same_length = |v: &Vec<[f32; 3]>, name: &str| -> Result<()> {
            match v.len() == n {
                true => Ok(()),
                false => Err(located(
                    src.path,
                    &attr(name),
                    format!("{} elements for {n} positions", v.len()),
                )),
            }
        };
        let mut normals = match p.get(&gltf::Semantic::Normals) {
            Some(a) => Some(read_floats::<3>(src, &a, &attr("NORMAL"))?),
            None => None,
        };
        // Morph targets at their weights: each target's displacements, times its weight, added;
        // or, where the weights are animated, the displacements kept for the GPU.
        let mut displaced = animated.then(|| vec![Displacement::default(); n]);
        for (k, target) in p.morph_targets().enumerate() {
            let w = weights.get(k).copied().unwrap_or(0.0);
            if w == 0.0 && displaced.is_none() {
                continue;
            }
            let at = |name: &str| format!("{at}.targets[{k}].{name}");
            let read = |a: Option<gltf::Accessor>, name: &str| -> Result<Option<Vec<[f32; 3]>>> {
                let Some(a) = a else { return Ok(None) };
                let d = read_floats::<3>(src, &a, &at(name))?;
                if d.len() != n {
                    let message = format!("{} elements for {n} vertices", d.len());
                    return Err(located(src.path, &at(name), message));
                }
                Ok(Some(d))
            };
            let dp = read(target.positions(), "POSITION")?;
            let dn = match normals.is_some() {
                true => read(target.normals(), "NORMAL")?,
                false => None,
            };
            let add = |into: &mut [[f32; 3]], d: &[[f32; 3]]| {
                for (v, d) in into.iter_mut().zip(d) {
                    *v = std::array::from_fn(|c| v[c] + w * d[c]);
                }
            };
            match displaced.as_mut() {
                Some(disp) => {
                    for (i, v) in disp.iter_mut().enumerate() {
                        v.position[k] = dp.as_ref().map_or([0.0; 3], |d| d[i]);
                        v.normal[k] = dn.as_ref().map_or([0.0; 3], |d| d[i]);
                    }
                }
                None => {
                    if let Some(d) = &dp {
                        add(&mut positions, d);
                    }
                    if let (Some(nrm), Some(d)) = (normals.as_mut(), &dn) {
                        add(nrm, d);
                    }
                }
            }
        }
        let (set, transform) = material::texcoord_set(&p.material());
        let uv_name = format!("TEXCOORD_{set}");
        let texcoords = match p.get(&gltf::Semantic::TexCoords(set)) {
            Some(a) => {
                let mut uv = read_floats::<2>(src, &a, &attr(&uv_name))?;
                if uv.len() != n {
                    return Err(located(
                        src.path,
                        &attr(&uv_name),
                        format!("{} elements for {n} positions", uv.len()),
                    ));
                }
                if let Some(t) = transform {
                    for c in &mut uv {
                        *c = [
                            t[0][0] * c[0] + t[0][1] * c[1] + t[0][2],
                            t[1][0] * c[0] + t[1][1] * c[1] + t[1][2],
                        ];
                    }
                }
                Some(uv)
            }
            None => None,
        };
        // COLOR_0: RGB or RGBA (alpha not read), float or normalised integers, linear.
        let colors = match p.get(&gltf::Semantic::Colors(0)) {
            Some(a) => {
                let width = a.dimensions().multiplicity().clamp(3, 4);
                let rgb: Vec<[f32; 3]> = match width {
                    3 => read_floats::<3>(src, &a, &attr("COLOR_0"))?,
                    _ => (read_floats::<4>(src, &a, &attr("COLOR_0"))?.iter())
                        .map(|c| [c[0], c[1], c[2]])
                        .collect(),
                };
                same_length(&rgb, "COLOR_0")?;
                if let Some(i) = rgb.iter().position(|c| c.iter().any(|&x| x < 0.0)) {
                    let message = format!("element {i} is negative: {:?}", rgb[i]);
                    return Err(located(src.path, &attr("COLOR_0"), message));
                }
                Some(rgb)
            }
            None => None,
        };
        let list: Vec<u32> = match p.indices() {
            Some(a) => read_indices(src, &a, &format!("{at}.indices"), n)?,
            None => (0..n as u32).collect(),
        };
        let indices = triangles(mode, &list);
        let name = format!(
            "{}#{}",
            m.name().map_or_else(|| format!("mesh {}", m.index()), str::to_string),
            p.index()
        );
        if let Some(v) = &normals {
            same_length(v, "NORMAL")?;
        }
        let given_normals = normals.is_some();
        let mut mesh = Mesh::from_arrays(name, positions, indices, normals, texcoords);
        mesh.colors = colors;
        if skinned {
            mesh.skin = influences(src, &p, &at, n, notes)?;
        }
        // Without NORMAL, each target's normal change is that of the averaged normals of its
        // shape (base + displacement), so that the lighting follows the morph.
        if let (Some(disp), false) = (displaced.as_mut(), given_normals) {
            for k in 0..p.morph_targets().len() {
                let moved = (mesh.positions.iter().zip(disp.iter()))
                    .map(|(p, d)| std::array::from_fn(|c| p[c] + d.position[k][c]))
                    .collect();
                let shape = Mesh::from_arrays(String::new(), moved, mesh.indices.clone(), None, None);
                for ((d, a), b) in disp.iter_mut().zip(&shape.normals).zip(&mesh.normals) {
                    d.normal[k] = std::array::from_fn(|c| a[c] - b[c]);
                }
            }
        }
        mesh.morphs = displaced;
        // Tangents only where a normal texture needs them: the file's where each is usable,
        // else MikkTSpace's, as the specification asks; MikkTSpace's too on a mesh morphed
        // away from its base (the targets' tangent displacements are not read).
        let morphed = !animated && weights.iter().any(|&w| w != 0.0) && p.morph_targets().len() > 0;
        if p.material().normal_texture().is_some() && mesh.texcoords.is_some() {
            if let (Some(a), false) = (p.get(&gltf::Semantic::Tangents), morphed) {
                let t = read_floats::<4>(src, &a, &attr("TANGENT"))?;
                if t.len() != mesh.positions.len() {
                    let message = format!("{} elements for {n} positions", t.len());
                    return Err(located(src.path, &attr("TANGENT"), message));
                }
                // Normalised, w to its sign (quantised tangents are close, not exact).
                let unit = |t: [f32; 4]| {
                    let len = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
                    [t[0] / len, t[1] / len, t[2] / len, if t[3] < 0.0 { -1.0 } else { 1.0 }]
                };
                let t: Vec<[f32; 4]> = t.into_iter().map(unit).collect();
                match t.iter().flatten().all(|c| c.is_finite()) {
                    true => mesh.tangents = Some(t),
                    false => notes.push(format!(
                        "a zero or non-finite TANGENT is replaced by MikkTSpace's tangents at {}",
                        attr("TANGENT")
                    )),
                }
            }
            if mesh.tangents.is_none() {
                mesh.generate_tangents();
            }
        }
        if mesh.indices.is_empty() {
            skipped.push(format!("{at} (no whole triangle)"));
            continue;
        }
        mesh.validate().map_err(|e| located(src.path, &at, e))?;
        if mesh.triangle_count() >= crate::mesh::REORDER_FROM_TRIANGLES {
            mesh.optimize();
        }
        if material::masked_away(&p.material()) {
            notes.push(format!(
                "alphaMode MASK with an alpha below its cutoff draws nothing at {at}"
            ));
            continue;
        }
        let (material, shading, double_sided) = material::map(src, &p.material(), &mesh, notes)?;
        out.push(PrimitiveMesh {
            index: p.index(),
            mesh: Arc::new(mesh),
            material,
            shading,
            double_sided,
        });
    }
    Ok(out)
}

/// Skin `s`: its joints' node paths (from `parents`) and inverse bind matrices (the
/// identity where it gives none).
fn read_skin(
    src: &Source,
    s: &gltf::Skin,
    parents: &[Option<usize>],
    notes: &mut Vec<String>,
) -> Result<Option<Arc<Skin>>> {
    let at = format!("skins[{}]", s.index());
    let mut joints: Vec<Vec<usize>> = Vec::new();
    for j in s.joints() {
        let mut path = vec![j.index()];
        while let Some(p) = parents[path[path.len() - 1]] {
            // A path longer than the nodes there are went round a cycle.
            if path.len() > parents.len() {
                let what = format!("joint node {} has a cycle above it", j.index());
                return Err(located(src.path, &format!("{at}.joints"), what));
            }
            path.push(p);
        }
        path.reverse();
        joints.push(path);
    }
    if joints.len() > crate::mesh::MAX_JOINTS {
        let max = crate::mesh::MAX_JOINTS;
        notes.push(format!(
            "a skin of more than {max} joints is not applied (its mesh is drawn rigid) at {at}.joints ({})",
            joints.len()
        ));
        return Ok(None);
    }
    let inverse_bind = match s.inverse_bind_matrices() {
        Some(a) => {
            let m = accessor::read_floats_any(src, &a, &format!("{at}.inverseBindMatrices"), 16)?;
            if m.len() < joints.len() {
                let what = format!("{} matrices for {} joints", m.len(), joints.len());
                return Err(located(src.path, &format!("{at}.inverseBindMatrices"), what));
            }
            let m: Vec<DMat4> = m.iter().take(joints.len()).map(|c| DMat4::from_cols_slice(c)).collect();
            if let Some(k) = m.iter().position(|m| m.row(3) != glam::DVec4::W) {
                let what = format!("matrix {k} is not affine (its last row is {})", m[k].row(3));
                return Err(located(src.path, &format!("{at}.inverseBindMatrices"), what));
            }
            m
        }
        None => vec![DMat4::IDENTITY; joints.len()],
    };
    let name = s.name().map_or_else(|| at.clone(), |n| format!("{at} ({n:?})"));
    Ok(Some(Arc::new(Skin {
        name,
        joints,
        inverse_bind,
    })))
}

/// A primitive's `JOINTS_n` and `WEIGHTS_n` (`n` vertices): each vertex's four strongest
/// joints with their weights scaled to sum to 1 (a vertex with more keeps its four strongest,
/// noted once); `None` unskinned.
fn influences(
    src: &Source,
    p: &gltf::Primitive,
    prefix: &str,
    n: usize,
    notes: &mut Vec<String>,
) -> Result<Option<Vec<Influence>>> {
    use gltf::accessor::DataType;
    let at = |name: String| format!("{prefix}.attributes.{name}");
    let mut sets = Vec::new();
    for set in 0.. {
        let (Some(j), Some(w)) = (
            p.get(&gltf::Semantic::Joints(set)),
            p.get(&gltf::Semantic::Weights(set)),
        ) else {
            break;
        };
        let joints_at = at(format!("JOINTS_{set}"));
        if !matches!(j.data_type(), DataType::U8 | DataType::U16) || j.normalized() {
            return Err(located(src.path, &joints_at, "joints must be unsigned bytes or shorts"));
        }
        let joints = read_floats::<4>(src, &j, &joints_at)?;
        let weights = read_floats::<4>(src, &w, &at(format!("WEIGHTS_{set}")))?;
        for (len, name) in [
            (joints.len(), joints_at.clone()),
            (weights.len(), at(format!("WEIGHTS_{set}"))),
        ] {
            if len != n {
                return Err(located(src.path, &name, format!("{len} elements for {n} positions")));
            }
        }
        sets.push((joints, weights));
    }
    if sets.is_empty() {
        return Ok(None);
    }
    let (mut more, mut none) = (0, 0);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut pairs: Vec<(u16, f32)> = (sets.iter())
            .flat_map(|(j, w)| (0..4).map(move |c| (j[i][c] as u16, w[i][c])))
            .filter(|p| p.1 != 0.0)
            .collect();
        more += (pairs.len() > 4) as usize;
        // A vertex no joint moves (exporters write some) follows the skin's first joint.
        if pairs.is_empty() {
            pairs.push((0, 1.0));
            none += 1;
        }
        let Some(s) = Influence::strongest(&pairs) else {
            let what = format!("vertex {i}'s weights are not non-negative with a positive sum: {pairs:?}");
            return Err(located(src.path, &at("WEIGHTS_0".into()), what));
        };
        out.push(s);
    }
    if more > 0 {
        notes.push(format!(
            "vertices moved by more than four joints keep their four strongest at {} ({more} vertices)",
            at("WEIGHTS_1".into())
        ));
    }
    if none > 0 {
        notes.push(format!(
            "vertices with no joint weight follow the skin's first joint at {} ({none} vertices)",
            at("WEIGHTS_0".into())
        ));
    }
    Ok(Some(out))
}

/// Triangle-list indices from a primitive's `list` in `mode` (strips and fans converted, the
/// winding of each kept as the specification orders it; an unfinished triangle dropped).
fn triangles(mode: gltf::mesh::Mode, list: &[u32]) -> Vec<u32> {
    use gltf::mesh::Mode;
    match mode {
        Mode::TriangleStrip => (2..list.len())
            .flat_map(|i| {
                let (a, b, c) = (list[i - 2], list[i - 1], list[i]);
                if i % 2 == 0 {
                    [a, b, c]
                } else {
                    [b, a, c]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..list.len()).flat_map(|i| [list[0], list[i - 1], list[i]]).collect(),
        _ => list[..list.len() - list.len() % 3].to_vec(),
    }
}

/// The bytes of buffer `b`: the GLB's binary chunk, a data URI, or a file beside the glTF.
fn load_buffer(path: &Path, policy: &PathPolicy, b: &gltf::Buffer, blob: Option<&[u8]>) -> Result<Vec<u8>> {
    let at = format!("buffers[{}]", b.index());
    let glb_chunk = b.index() == 0 && blob.is_some();
    if compression::is_fallback(b) && matches!(b.source(), gltf::buffer::Source::Bin) && !glb_chunk {
        return Ok(Vec::new()); // only compressed views point into it, and they are decoded
    }
    let bytes = match b.source() {
        gltf::buffer::Source::Bin => blob
            .ok_or_else(|| located(path, &at, "refers to the GLB binary chunk, and the file has none"))?
            .to_vec(),
        gltf::buffer::Source::Uri(uri) => uri_bytes(path, policy, uri, &format!("{at}.uri"))?,
    };
    if bytes.len() < b.length() {
        return Err(located(
            path,
            &format!("{at}.byteLength"),
            format!("{} bytes declared, {} present", b.length(), bytes.len()),
        ));
    }
    Ok(bytes)
}

/// The bytes `uri` names: a base64 data URI, or a file resolved under `policy`.
pub(crate) fn uri_bytes(path: &Path, policy: &PathPolicy, uri: &str, at: &str) -> Result<Vec<u8>> {
    if let Some(data) = uri.strip_prefix("data:") {
        let (_, payload) = data
            .split_once(";base64,")
            .ok_or_else(|| located(path, at, "a data URI that is not base64"))?;
        use base64::Engine as _;
        return base64::engine::general_purpose::STANDARD
            .decode(payload)
            .map_err(|e| located(path, at, format!("bad base64: {e}")));
    }
    let file: PathBuf = policy.resolve(path, &percent_decoded(uri))?;
    std::fs::read(&file).map_err(|source| Error::Io { path: file, source })
}

/// `uri` with its %XX escapes decoded (glTF URIs are URI-encoded; file names rarely are).
fn percent_decoded(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        match (
            b[i],
            b.get(i + 1).copied().and_then(hex),
            b.get(i + 2).copied().and_then(hex),
        ) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                i += 3;
            }
            (c, _, _) => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The gltf crate's error, located: a validation error names its JSON path.
fn parse_error(path: &Path, e: gltf::Error) -> Error {
    match e {
        gltf::Error::Validation(errors) => match errors.first() {
            Some((at, what)) => located(path, &at.to_string(), what),
            None => located(path, "(document)", "invalid"),
        },
        other => Error::Scene {
            path: Some(path.to_path_buf()),
            message: format!("not a glTF 2.0 file: {other}"),
        },
    }
}
