//! The README's annotated scene file is a real scene: it parses and renders.

mod common;

#[test]
fn the_readme_scene_example_loads_and_renders() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let start = readme.find("```toml\n").expect("README has a toml block") + 8;
    let end = start + readme[start..].find("```").unwrap();
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("readme-scene");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("example.toml");
    std::fs::write(&path, &readme[start..end]).unwrap();
    let mut scene = ashade::Scene::load(&path).unwrap_or_else(|e| panic!("README example: {e}"));
    scene.size = (64, 64);
    let mut r = common::renderer();
    r.render(&scene).unwrap();
    common::assert_clean(r);
}
