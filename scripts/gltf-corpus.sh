#!/usr/bin/env bash
# Renders every .gltf and .glb under DIR (the Khronos sample models, say) with ashade and
# prints a Markdown table: an image with its triangles and warnings, or the one line a refused
# file gives. Exits 1 if any file crashed the binary (an exit other than 0 or 2) or printed more
# than one line on a refusal.
#
#     bash scripts/gltf-corpus.sh DIR [OUT]      # images go to OUT (default: a temporary folder)
set -euo pipefail
dir=${1:?usage: gltf-corpus.sh DIR [OUT]}
out=${2:-$(mktemp -d)}
bin=${ASHADE_BIN:-${CARGO_TARGET_DIR:-$HOME/.cache/ashade/target}/debug/ashade}
[ -x "$bin" ] || { echo "gltf-corpus: no ashade at $bin (run make render first, or set ASHADE_BIN)" >&2; exit 2; }
mkdir -p "$out"
bad=0
echo "| file | result |"
echo "|---|---|"
while IFS= read -r -d '' f; do
  name=$(basename "$f")
  set +e
  err=$("$bin" render "$f" -o "$out/${name%.*}.png" --size 256x256 2>&1 >/dev/null)
  rc=$?
  set -e
  line=$(printf '%s' "$err" | { grep -v '^wrote ' || true; } | tr '\n' ' ' | sed 's/|/\\|/g; s/ *$//')
  case $rc in
    0) echo "| $name | image${line:+; $line} |" ;;
    2) lines=$(printf '%s\n' "$err" | grep -c .)
       [ "$lines" -eq 1 ] || bad=1
       echo "| $name | refused: $line |" ;;
    *) bad=1; echo "| $name | CRASHED (exit $rc): $line |" ;;
  esac
done < <(find "$dir" \( -name '*.gltf' -o -name '*.glb' \) -print0 | sort -z)
exit $bad
