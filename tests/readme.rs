//! The annotated scene file of docs/scene-format.md (linked from the README) is a real scene:
//! it parses and renders.

mod common;

#[test]
fn the_documented_scene_example_loads_and_renders() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scene-format.md")).unwrap();
    let start = readme.find("```toml\n").expect("docs/scene-format.md has a toml block") + 8;
    let end = start + readme[start..].find("```").unwrap();
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("readme-scene");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("example.toml");
    std::fs::write(&path, &readme[start..end]).unwrap();
    let mut scene = ashade::Scene::load(&path).unwrap_or_else(|e| panic!("docs/scene-format.md example: {e}"));
    scene.size = (64, 64);
    let mut r = common::renderer();
    r.render(&scene).unwrap();
    common::assert_clean(r);
}

#[test]
fn the_readme_stays_short_and_links_every_moved_page() {
    let root = env!("CARGO_MANIFEST_DIR");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    assert!(readme.len() <= 16 * 1024, "README is {} bytes", readme.len());
    for page in [
        "docs/scene-format.md",
        "docs/sequences.md",
        "docs/errors-and-limits.md",
        "docs/extremes.md",
        "docs/testing.md",
        "docs/conformance.md",
        "docs/modes.md",
        "docs/bench/README.md",
    ] {
        assert!(readme.contains(&format!("]({page}")), "README does not link {page}");
        assert!(std::path::Path::new(root).join(page).exists(), "{page} is missing");
    }
}
