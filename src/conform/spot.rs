//! Spot (Keenan Crane, CC0; assets/models/CREDITS.md), built into the library so that
//! `ashade conform` needs nothing beside the binary: its OBJ, MTL and texture are written to
//! a temporary folder, loaded through the ordinary OBJ path, and the folder removed.

use std::sync::OnceLock;

use crate::{Error, Result, Scene};

const FILES: [(&str, &[u8]); 3] = [
    ("spot.obj", include_bytes!("../../assets/models/spot/spot.obj")),
    ("spot.mtl", include_bytes!("../../assets/models/spot/spot.mtl")),
    (
        "spot-uv-grid.png",
        include_bytes!("../../assets/models/spot/spot-uv-grid.png"),
    ),
];

fn load() -> std::result::Result<Scene, String> {
    let dir = tempfile::tempdir().map_err(|e| format!("a temporary folder for Spot: {e}"))?;
    for (name, bytes) in FILES {
        std::fs::write(dir.path().join(name), bytes).map_err(|e| format!("writing {name}: {e}"))?;
    }
    Scene::from_obj(&dir.path().join("spot.obj")).map_err(|e| e.to_string())
}

/// Spot framed as `ashade render spot.obj` frames it, its texture loaded.
pub(super) fn scene() -> Result<Scene> {
    static SPOT: OnceLock<std::result::Result<Scene, String>> = OnceLock::new();
    SPOT.get_or_init(load)
        .clone()
        .map_err(|e| Error::Internal(format!("the built-in Spot: {e}")))
}
