#!/usr/bin/env bash
# Builds ashade from an empty target directory, as a fresh clone on a fresh machine would,
# checks every SPIR-V module with spirv-val, renders the canonical scene with the result, and
# says how long the build took. CI runs it after `make test`.
set -euo pipefail
cd "$(dirname "$0")/.."
fresh=$(mktemp -d "${TMPDIR:-/tmp}/ashade-fresh.XXXXXX")
trap 'rm -rf "$fresh"' EXIT
features=()
[ "${ASHADE_SHADERC:-glslc}" = crate ] && features=(--features ashade/shaderc-crate)
echo "check-fresh: building in an empty target directory ($fresh), about 3 minutes" >&2
start=$(date +%s)
CARGO_TARGET_DIR="$fresh" cargo build --quiet "${features[@]}"
took=$(( $(date +%s) - start ))
modules=("$fresh"/debug/build/ashade-*/out/*.spv)
if [ ! -e "${modules[0]}" ]; then
  echo "check-fresh: no SPIR-V modules were built" >&2
  exit 1
fi
for spv in "${modules[@]}"; do
  spirv-val --target-env vulkan1.1 "$spv"
done
"$fresh/debug/ashade" render -q -o "$fresh/ashade.png" >/dev/null
[ -s "$fresh/ashade.png" ]
echo "check-fresh: built in ${took} s; ${#modules[@]} SPIR-V modules valid; the canonical scene renders"
