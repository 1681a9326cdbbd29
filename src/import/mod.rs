//! Importers: the files ashade reads that are not its own scene files, each turned into a
//! [`Scene`]: ashade's TOML scene files, glTF 2.0 ([`gltf`]); OBJ is read by [`crate::mesh`], and the one rule that picks
//! the reader by a file's extension. [`Scene`] itself depends on no importer.

pub mod gltf;
mod scene_file;

use std::path::Path;

use crate::paths::PathPolicy;
use crate::{Result, Scene};

impl Scene {
    /// Loads a scene file (TOML; see the README for the format). Files it names must lie in
    /// its folder.
    pub fn load(path: &Path) -> Result<Scene> {
        scene_file::load(path, &PathPolicy::confined_to_folder_of(path))
    }

    /// A glTF 2.0 scene (`.gltf` or `.glb`; see [`gltf`](crate::import::gltf)), lit like the canonical
    /// scene, framed by the camera. Files it names must lie in its folder.
    pub fn from_gltf(path: &Path) -> Result<Scene> {
        gltf::load(path, &PathPolicy::confined_to_folder_of(path))
    }

    /// Loads `path` as an OBJ when it ends in `.obj`, as glTF when it ends in `.gltf` or
    /// `.glb`, else as a scene file; with `allow_outside_paths` the files it names may lie
    /// anywhere.
    pub fn open(path: &Path, allow_outside_paths: bool) -> Result<Scene> {
        let policy = if allow_outside_paths {
            PathPolicy::unrestricted()
        } else {
            PathPolicy::confined_to_folder_of(path)
        };
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("obj") => Scene::from_obj_in(path, &policy),
            Some("gltf" | "glb") => gltf::load(path, &policy),
            _ => scene_file::load(path, &policy),
        }
    }
}
