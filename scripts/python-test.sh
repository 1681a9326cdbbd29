#!/usr/bin/env bash
# The Python package's tests: a virtual environment under ~/.cache/ashade (created once),
# maturin, numpy, pytest, OpenEXR, trimesh and Ray in it (pip skips what is there), the extension built into it
# with `maturin develop` in the shared target directory, then pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${ASHADE_VENV:-$HOME/.cache/ashade/venv}"
if [ ! -x "$venv/bin/python" ]; then
    echo "python: creating a virtual environment in $venv" >&2
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "maturin>=1.8,<2" patchelf "numpy>=1.21" "pytest>=7" "OpenEXR>=3.2" trimesh "ray>=2.9"
(cd python && VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" maturin develop --quiet)
ASHADE_VALIDATION=1 ASHADE_BIN="${CARGO_TARGET_DIR:-$HOME/.cache/ashade/target}/debug/ashade" \
    "$venv/bin/python" -m pytest -q python/tests
