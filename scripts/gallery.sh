#!/usr/bin/env bash
# Regenerates the README's gallery in docs/gallery/ with the commands the README shows.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${ASHADE:-${CARGO_TARGET_DIR:-$HOME/.cache/ashade/target}/debug/ashade}
out=docs/gallery
mkdir -p "$out"
scene=assets/scenes/lecture-sphere.toml
for mode in flat gouraud phong blinn-phong textured; do
  "$bin" render "$scene" --mode "$mode" -o "$out/$mode.png"
done
"$bin" render "$scene" --mode gooch --background 1,1,1 -o "$out/gooch.png"
"$bin" render "$scene" --mode blinn-phong --interpolation vertex --tessellation 8 -o "$out/blinn-phong-vertex-8.png"
"$bin" render "$scene" --mode blinn-phong --tessellation 8 -o "$out/blinn-phong-pixel-8.png"
"$bin" render assets/models/spot/spot.obj --mode textured -o "$out/spot-textured.png"
"$bin" render assets/models/teapot.obj --mode gooch --background 1,1,1 -o "$out/teapot-gooch.png"
"$bin" render assets/models/teapot.obj -o "$out/teapot-flat.png"
# The glTF sample: Spot written as a GLB with a camera (`ashade-lab export assets/models/spot/spot.obj
# --orbit 140 --glb assets/models/spot/spot.glb`), its base colour texture sRGB.
"$bin" render assets/models/spot/spot.glb --srgb -o "$out/spot-glb-textured.png"
"$bin" render assets/models/spot/spot.glb --mode gooch --background 1,1,1 -o "$out/spot-glb-gooch.png"
# glTF's per-pixel features (made by `python3 lab/gltf-features.py`), and lit per vertex.
"$bin" render assets/models/features.gltf --background 1,1,1 -o "$out/features.png"
"$bin" render assets/models/features.gltf --background 1,1,1 --interpolation vertex -o "$out/features-vertex.png"
# A skinned, animated arm (made by `python3 lab/gltf-skinned.py`): t = 0.5 s, and frame 0.
"$bin" render assets/models/skinned.gltf --frames 15..16 -q -o "$out/skinned-{:02}.png"
"$bin" render assets/models/skinned.gltf --frames 0..1 -q -o "$out/skinned-{:02}.png"
# Shadow maps (docs/shadows.md): the sphere over a plane, Blinn-Phong and Gooch.
"$bin" render assets/scenes/shadows.toml -o "$out/shadows.png"
"$bin" render assets/scenes/shadows.toml --mode gooch -o "$out/shadows-gooch.png"
