#!/usr/bin/env bash
# Builds ashade (dev profile, or the cargo arguments given) and says what a first build will
# cost; a warm build of the binary is quiet, a build of the test targets shows cargo's
# progress lines. Used by `make render` and `make test`.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${CARGO_TARGET_DIR:-target}
features=()
[ "${ASHADE_SHADERC:-glslc}" = crate ] && features=(--features ashade/shaderc-crate)
if [ ! -e "$target/debug/ashade" ]; then
  if [ "${ASHADE_SHADERC:-glslc}" = crate ]; then
    echo "build: first build in $target: ashade, its dependencies and shaderc from source (about 15 minutes on 2 cores, once per machine)" >&2
  else
    echo "build: first build in $target: ashade and its dependencies, shaders with glslc (about 3 minutes on 2 cores, once per machine)" >&2
  fi
  cargo build "${features[@]}" "$@"
elif [[ " $* " == *" --tests "* ]]; then
  # The test targets of a fresh clone compile for minutes even where the binary is built:
  # cargo's own lines show which crate it is on ("Finished" alone when nothing changed).
  echo "build: the test targets (about 2.5 minutes on 2 cores the first time in a clone)" >&2
  cargo build "${features[@]}" "$@"
else
  cargo build --quiet "${features[@]}" "$@"
fi
