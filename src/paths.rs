//! Where files named inside other files may live.
//!
//! A scene names meshes and textures; an OBJ names its material library; an MTL names
//! textures. Such paths are resolved against the naming file's folder and, unless the user
//! allows it, must stay inside the *root* — the folder of the file the user gave — so a
//! downloaded scene cannot read `/etc/passwd` or `../../secret.png`. The check is made on the
//! lexically normalised absolute path and again on the canonical path when the file exists
//! (a symbolic link out of the folder is refused too).

use std::path::{Component, Path, PathBuf};

use crate::{Error, Result};

/// The rule for paths named inside files.
#[derive(Clone, Debug)]
pub struct PathPolicy {
    /// Paths must resolve inside this folder; `None` allows any path.
    pub root: Option<PathBuf>,
}

impl PathPolicy {
    /// Paths confined to the folder holding `file`.
    pub fn confined_to_folder_of(file: &Path) -> PathPolicy {
        let folder = file
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        PathPolicy {
            root: Some(normalise(folder)),
        }
    }

    /// Any path allowed (`--allow-outside-paths`).
    pub fn unrestricted() -> PathPolicy {
        PathPolicy { root: None }
    }

    /// Resolves `name`, written in `naming_file`, against that file's folder, refusing it when
    /// it leaves the root.
    pub fn resolve(&self, naming_file: &Path, name: &str) -> Result<PathBuf> {
        let folder = naming_file.parent().unwrap_or(Path::new("."));
        let joined = folder.join(name);
        let Some(root) = &self.root else { return Ok(joined) };
        let lexical = normalise(&joined);
        let canonical_root = root.canonicalize().unwrap_or_else(|_| root.clone());
        let inside =
            lexical.starts_with(root) && joined.canonicalize().map_or(true, |c| c.starts_with(&canonical_root));
        if inside {
            Ok(joined)
        } else {
            Err(Error::Scene {
                path: Some(naming_file.to_path_buf()),
                message: format!(
                    "{name:?} resolves to {}, outside {} (pass --allow-outside-paths to permit)",
                    lexical.display(),
                    root.display()
                ),
            })
        }
    }
}

/// The absolute path with `.` and `..` folded, without touching the file system.
fn normalise(p: &Path) -> PathBuf {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_are_refused_and_inside_paths_resolve() {
        let scene = Path::new("/tmp/scenes/a/scene.toml");
        let p = PathPolicy::confined_to_folder_of(scene);
        assert!(p.resolve(scene, "mesh.obj").is_ok());
        assert!(p.resolve(scene, "sub/../mesh.obj").is_ok());
        for bad in ["/etc/passwd", "../x.png", "../../x.png", "sub/../../x.png"] {
            assert!(p.resolve(scene, bad).is_err(), "{bad} should be refused");
        }
        assert!(PathPolicy::unrestricted().resolve(scene, "/etc/passwd").is_ok());
    }
}
