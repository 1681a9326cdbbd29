//! Wavefront OBJ (+MTL) loading through `tobj`, guarded.
//!
//! `tobj` 4.0.5 panics in debug builds on some out-of-range relative indices (a multiply
//! overflow), can return a wrong normal for a wrapped index in release builds, and accepts
//! non-finite coordinates. So the file is first scanned line by line here — every `v`, `vt`,
//! `vn` must hold finite f32 numbers and every `f` index must name an existing element —
//! which lets errors name the line; only then is `tobj` called, and its result is validated
//! again as a [`Mesh`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::{vertex_normals, Mesh};
use crate::paths::PathPolicy;
use crate::{Error, Result};

/// The material of an OBJ's first face group, as far as the shading models use it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjMaterial {
    /// Material name in the MTL.
    pub name: String,
    /// `Kd`: diffuse reflectance c_r.
    pub diffuse: Option<[f32; 3]>,
    /// `Ks`: specular colour.
    pub specular: Option<[f32; 3]>,
    /// `Ns`: Phong exponent p.
    pub shininess: Option<f32>,
    /// `map_Kd`, relative to the OBJ's folder.
    pub diffuse_texture: Option<PathBuf>,
}

fn mesh_error(path: &Path, line: usize, message: impl Into<String>) -> Error {
    Error::Mesh {
        path: path.to_path_buf(),
        line: Some(line),
        message: message.into(),
    }
}

/// Resolves one OBJ index (1-based, or negative relative to the `count` seen so far).
fn resolve(path: &Path, line: usize, what: &str, token: &str, count: usize) -> Result<()> {
    let i: i64 = token
        .parse()
        .map_err(|_| mesh_error(path, line, format!("{what} index {token:?} is not an integer")))?;
    let ok = match i {
        0 => false,
        i if i > 0 => (i as u64) <= count as u64,
        i => i.unsigned_abs() <= count as u64,
    };
    if ok {
        Ok(())
    } else {
        Err(mesh_error(
            path,
            line,
            format!("{what} index {i} is out of range: {count} {what}s defined so far (indices are 1-based)"),
        ))
    }
}

/// Checks every element line; see the module docs.
fn prescan(path: &Path, text: &str) -> Result<()> {
    let (mut v, mut vt, mut vn) = (0usize, 0usize, 0usize);
    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        let mut words = raw.split('#').next().unwrap_or("").split_whitespace();
        let Some(tag) = words.next() else { continue };
        let numbers = |need: usize, words: std::str::SplitWhitespace| -> Result<()> {
            let mut got = 0;
            for w in words {
                let x: f64 = w
                    .parse()
                    .map_err(|_| mesh_error(path, line, format!("{w:?} is not a number")))?;
                if !x.is_finite() || x.abs() > f32::MAX as f64 {
                    return Err(mesh_error(
                        path,
                        line,
                        format!("coordinate {w} is not a finite 32-bit float"),
                    ));
                }
                got += 1;
            }
            if got < need {
                return Err(mesh_error(
                    path,
                    line,
                    format!("`{tag}` needs at least {need} numbers, found {got}"),
                ));
            }
            Ok(())
        };
        match tag {
            "v" => {
                numbers(3, words)?;
                v += 1;
            }
            "vt" => {
                numbers(1, words)?;
                vt += 1;
            }
            "vn" => {
                numbers(3, words)?;
                vn += 1;
            }
            "f" => {
                let mut corners = 0;
                for w in words {
                    let mut parts = w.split('/');
                    let pi = parts.next().unwrap_or("");
                    resolve(path, line, "vertex", pi, v)?;
                    if let Some(t) = parts.next().filter(|t| !t.is_empty()) {
                        resolve(path, line, "texture coordinate", t, vt)?;
                    }
                    if let Some(nm) = parts.next().filter(|t| !t.is_empty()) {
                        resolve(path, line, "normal", nm, vn)?;
                    }
                    corners += 1;
                }
                if corners < 3 {
                    return Err(mesh_error(
                        path,
                        line,
                        format!("a face needs at least 3 vertices, found {corners}"),
                    ));
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// What loading an OBJ gives.
#[derive(Clone, Debug)]
pub struct LoadedObj {
    /// The triangles, all groups merged.
    pub mesh: Mesh,
    /// The material of the first group, from its MTL, if it has one.
    pub material: Option<ObjMaterial>,
    /// Problems worth telling the user (a missing MTL, say), never silently ignored.
    pub warnings: Vec<String>,
}

/// How [`load_obj`] reads a file.
#[derive(Clone, Debug, Default)]
pub struct ObjOptions {
    /// Reorder the mesh for the vertex cache and fetch (`Some(true)`), keep it in file order
    /// (`Some(false)`, to measure what the reorder buys), or reorder from
    /// [`REORDER_FROM_TRIANGLES`] up (`None`).
    pub reorder: Option<bool>,
    /// Where its `mtllib` may point; `None`: inside the OBJ's own folder.
    pub policy: Option<PathPolicy>,
}

impl ObjOptions {
    /// Reordered by default, its files resolved under `policy`.
    pub fn within(policy: &PathPolicy) -> ObjOptions {
        ObjOptions {
            reorder: None,
            policy: Some(policy.clone()),
        }
    }
}

/// Meshes at least this large are reordered by default: below it the reorder bought nothing
/// measurable (`ashade-lab mesh-order`, docs/bench/mesh-order.md).
pub const REORDER_FROM_TRIANGLES: usize = 20_000;

/// Loads an OBJ file as one triangle mesh (all its groups merged), with vertex normals from
/// the file where every face gives them and computed as averaged face normals otherwise, and
/// the material of its first group (MTL problems are reported as warnings through the
/// returned list, never silently ignored).
pub fn load_obj(path: &Path, options: &ObjOptions) -> Result<LoadedObj> {
    let confined;
    let policy = match &options.policy {
        Some(p) => p,
        None => {
            confined = PathPolicy::confined_to_folder_of(path);
            &confined
        }
    };
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    prescan(path, &text)?;
    let (models, materials, warnings) = parse(path, &text, policy)?;
    let (mut mesh, material_id) = merge(path, &models)?;
    // Scanned meshes come in file order, which is slow to rasterise on lavapipe (see the
    // mesh-order measurements in docs/bench/); the reorder changes no pixel.
    if (options.reorder).unwrap_or(mesh.triangle_count() >= REORDER_FROM_TRIANGLES) {
        mesh.optimize();
    }
    mesh.validate()?;
    let material = material_id.and_then(|id| materials.get(id)).map(|m| ObjMaterial {
        name: m.name.clone(),
        diffuse: m.diffuse,
        specular: m.specular,
        shininess: m.shininess,
        diffuse_texture: m.diffuse_texture.as_ref().map(PathBuf::from),
    });
    Ok(LoadedObj {
        mesh,
        material,
        warnings,
    })
}

/// tobj's models and materials of `text` (prescanned), with a warning for a material library
/// that cannot be read. A library outside the allowed folder is an error.
fn parse(path: &Path, text: &str, policy: &PathPolicy) -> Result<(Vec<tobj::Model>, Vec<tobj::Material>, Vec<String>)> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let mut reader = std::io::BufReader::new(text.as_bytes());
    // tobj asks for each material library by the name in the file; one that leaves the
    // allowed folder is not opened, and the load fails after tobj returns.
    let refused: std::cell::RefCell<Option<Error>> = std::cell::RefCell::new(None);
    let open_mtl = |mtl: &Path| match policy.resolve(path, &mtl.to_string_lossy()) {
        Ok(p) => tobj::load_mtl(p),
        Err(e) => {
            refused.borrow_mut().get_or_insert(e);
            Err(tobj::LoadError::OpenFileFailed)
        }
    };
    // The prescan rules out the inputs tobj is known to panic on; the guard turns any other
    // panic inside it into an error instead of a crash.
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut reader, &options, open_mtl)
    }))
    .map_err(|_| Error::Mesh {
        path: path.to_path_buf(),
        line: None,
        message: "the OBJ parser failed on this file".into(),
    })?;
    let (models, materials) = loaded.map_err(|e| Error::Mesh {
        path: path.to_path_buf(),
        line: None,
        message: format!("cannot parse: {e}"),
    })?;
    if let Some(e) = refused.into_inner() {
        return Err(e);
    }
    let mut warnings = Vec::new();
    let materials = match materials {
        Ok(m) => m,
        Err(tobj::LoadError::OpenFileFailed) => {
            warnings.push(format!(
                "{}: its material library cannot be opened; using the default material",
                path.display()
            ));
            Vec::new()
        }
        Err(e) => {
            warnings.push(format!(
                "{}: material library: {e}; using the default material",
                path.display()
            ));
            Vec::new()
        }
    };
    Ok((models, materials, warnings))
}

/// All `models` merged into one mesh, each distinct (position, texcoord, normal) triple one
/// vertex, with the file's normals where every face has them and averaged face normals
/// elsewhere; and the first model's material id.
fn merge(path: &Path, models: &[tobj::Model]) -> Result<(Mesh, Option<usize>)> {
    let mut mesh = Mesh {
        name: path.display().to_string(),
        ..Mesh::default()
    };
    let mut file_normals: Vec<[f32; 3]> = Vec::new();
    let mut texcoords: Vec<[f32; 2]> = Vec::new();
    // vertex -> first vertex at the same point: files often repeat a position under several
    // indices, and the lecture's average runs over every triangle meeting at the point.
    let mut point_of: Vec<usize> = Vec::new();
    let mut first_at: HashMap<[u32; 3], usize> = HashMap::new();
    let (mut all_have_normals, mut all_have_uv) = (true, true);
    let mut material_id = None;
    for model in models {
        let m = &model.mesh;
        if m.indices.is_empty() {
            continue;
        }
        material_id = material_id.or(m.material_id);
        let has_n = !m.normal_indices.is_empty();
        let has_t = !m.texcoord_indices.is_empty();
        all_have_normals &= has_n;
        all_have_uv &= has_t;
        let mut seen: HashMap<(u32, u32, u32), u32> = HashMap::new();
        for (k, &pi) in m.indices.iter().enumerate() {
            let ti = if has_t { m.texcoord_indices[k] } else { u32::MAX };
            let ni = if has_n { m.normal_indices[k] } else { u32::MAX };
            let next = mesh.positions.len() as u32;
            let idx = *seen.entry((pi, ti, ni)).or_insert_with(|| {
                let p = pi as usize * 3;
                mesh.positions
                    .push([m.positions[p], m.positions[p + 1], m.positions[p + 2]]);
                file_normals.push(if has_n {
                    let n = ni as usize * 3;
                    [m.normals[n], m.normals[n + 1], m.normals[n + 2]]
                } else {
                    [0.0; 3]
                });
                texcoords.push(if has_t {
                    // OBJ puts v = 0 at the bottom of the image; ashade (like Vulkan) at the top.
                    let t = ti as usize * 2;
                    [m.texcoords[t], 1.0 - m.texcoords[t + 1]]
                } else {
                    [0.0; 2]
                });
                let at = mesh.positions[next as usize].map(|c| (c + 0.0).to_bits());
                point_of.push(*first_at.entry(at).or_insert(next as usize));
                next
            });
            mesh.indices.push(idx);
        }
    }
    if mesh.indices.is_empty() {
        return Err(Error::Mesh {
            path: path.to_path_buf(),
            line: None,
            message: "nothing to render: the file has no faces".into(),
        });
    }
    let averaged = vertex_normals(&mesh.positions, &mesh.indices, &point_of);
    // A zero or non-finite normal in the file is replaced by the averaged face normal.
    mesh.normals = if all_have_normals {
        super::given_or_averaged(&file_normals, &averaged)
    } else {
        averaged
    };
    mesh.texcoords = all_have_uv.then_some(texcoords);
    Ok((mesh, material_id))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_text(text: &str) -> Result<Mesh> {
        let dir = std::env::temp_dir().join(format!("ashade-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(format!("t{}.obj", text.len()));
        std::fs::write(&p, text).unwrap();
        load_obj(&p, &ObjOptions::default()).map(|o| o.mesh)
    }

    const TRI: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

    #[test]
    fn triangle_gets_face_normal() {
        let m = load_text(&format!("{TRI}f 1 2 3\n")).unwrap();
        assert_eq!(m.triangle_count(), 1);
        assert_eq!(m.normals[0], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn bad_indices_name_the_line() {
        for face in [
            "f 0 1 2",
            "f 1 2 4",
            "f -9223372036854775807 1 2",
            "f 1/-100 2/1 3/1",
            "f 1//-100 2//1 3//1",
            "f 1 2",
        ] {
            let e = load_text(&format!("{TRI}vt 0 0\nvn 0 0 1\n{face}\n"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(":6:"), "{face}: {e}");
        }
    }

    #[test]
    fn non_finite_coordinates_are_refused() {
        for v in ["v nan 0 0", "v inf 0 0", "v 1e39 0 0"] {
            let e = load_text(&format!("{TRI}{v}\nf 1 2 3\n")).unwrap_err().to_string();
            assert!(e.contains(":4:"), "{v}: {e}");
        }
    }

    #[test]
    fn zero_normal_is_replaced() {
        let m = load_text(&format!("{TRI}vn 0 0 0\nf 1//1 2//1 3//1\n")).unwrap();
        assert_eq!(m.normals[1], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn optimizing_keeps_every_triangle() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 5 5 5\nf 1 2 3\nf 2 4 3\n";
        let dir = std::env::temp_dir().join(format!("ashade-obj-opt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("quad.obj");
        std::fs::write(&p, text).unwrap();
        let m = load_obj(
            &p,
            &ObjOptions {
                reorder: Some(true),
                ..Default::default()
            },
        )
        .unwrap()
        .mesh;
        assert_eq!(m.triangle_count(), 2);
        assert_eq!(m.positions.len(), 4, "the unused vertex is dropped");
        let mut tris: Vec<[[i32; 3]; 3]> = (0..2)
            .map(|t| {
                let mut c = m.triangle(t).map(|i| m.positions[i].map(|x| x as i32));
                c.sort();
                c
            })
            .collect();
        tris.sort();
        assert_eq!(
            tris,
            vec![[[0, 0, 0], [0, 1, 0], [1, 0, 0]], [[0, 1, 0], [1, 0, 0], [1, 1, 0]]]
        );
    }

    #[test]
    fn empty_file_is_nothing_to_render() {
        let e = load_text("# nothing\n").unwrap_err().to_string();
        assert!(e.contains("nothing to render"), "{e}");
    }
}
