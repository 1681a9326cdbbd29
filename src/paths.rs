//! Where files named inside other files may live, and the one pattern language output names
//! are written in ([`expand`]).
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

/// A value an output-name pattern can hold.
#[derive(Clone, Copy, Debug)]
pub enum Field<'a> {
    /// Text, as it is.
    Text(&'a str),
    /// A number, which `{key:0N}` pads with zeros to N digits.
    Number(u64),
}

/// `pattern` with each placeholder replaced: `{key}`, or `{key:0N}` for a number zero-padded
/// to N digits, takes the value of `key` in `fields`; `{}` and `{:0N}` name the key `""` (a
/// sequence's frame number). The one language of output names: turntable and animation frames
/// (`frame-{:04}.png`), batch outputs (`{name}/{mode}-{view:03}.png`). An unknown key, a
/// brace left open or a width that is no number is an error naming the pattern.
pub fn expand(pattern: &str, fields: &[(&str, Field<'_>)]) -> Result<String> {
    let bad = |expected: String| Error::limit("output pattern", pattern, expected);
    let keys = || {
        let named: Vec<String> = (fields.iter())
            .map(|(k, _)| if k.is_empty() { "{}".into() } else { format!("{{{k}}}") })
            .collect();
        named.join(", ")
    };
    let (mut out, mut rest) = (String::new(), pattern);
    while let Some(start) = rest.find('{') {
        out.push_str(&rest[..start]);
        let end = rest[start..]
            .find('}')
            .map(|e| start + e)
            .ok_or_else(|| bad("every { closed by a }".into()))?;
        let spec = &rest[start + 1..end];
        let (key, width) = match spec.split_once(':') {
            Some((key, w)) => {
                let digits = w
                    .strip_prefix('0')
                    .and_then(|d| d.parse::<usize>().ok())
                    .ok_or_else(|| bad(format!("{{{key}:0N}} with N digits")))?;
                (key, Some(digits))
            }
            None => (spec, None),
        };
        let value = fields
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| *v)
            .ok_or_else(|| bad(format!("placeholders among {}", keys())))?;
        match (value, width) {
            (Field::Number(n), Some(w)) => out.push_str(&format!("{n:0w$}")),
            (Field::Number(n), None) => out.push_str(&n.to_string()),
            (Field::Text(t), None) => out.push_str(t),
            (Field::Text(_), Some(_)) => return Err(bad(format!("{{{key}}} without a width (it is text)"))),
        }
        rest = &rest[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pattern language, against names worked out by hand.
    #[test]
    fn patterns_expand_their_placeholders_and_refuse_what_they_cannot() {
        let f = [
            ("name", Field::Text("spot")),
            ("view", Field::Number(7)),
            ("", Field::Number(42)),
        ];
        assert_eq!(expand("{name}/{view:03}-{}.png", &f).unwrap(), "spot/007-42.png");
        assert_eq!(expand("plain.png", &f).unwrap(), "plain.png");
        for bad in ["{mode}.png", "{name:03}.png", "{view:3}.png", "{view.png", "{:0x}.png"] {
            let e = expand(bad, &f).unwrap_err().to_string();
            assert!(e.contains(bad), "{bad}: {e}");
        }
    }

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
