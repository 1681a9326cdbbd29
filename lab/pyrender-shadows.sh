#!/usr/bin/env bash
# ashade's shadow maps against pyrender's (lab/pyrender_shadows.py): writes OUT/pyrender.md.
#   bash lab/pyrender-shadows.sh [OUT]    (default docs/bench)
# Sets up what it needs, once: Debian's OSMesa (pyrender's offscreen OpenGL without a GPU) and
# a virtual environment of its own, since pyrender 0.1.45 wants numpy below 2 and a PyOpenGL
# newer than the 3.1.0 it pins (whose OSMesa binding lacks OSMesaCreateContextAttribs).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ldconfig -p | grep -q libOSMesa.so; then
    echo "pyrender-shadows: installing libosmesa6" >&2
    apt-get install -y -q libosmesa6 >/dev/null
fi
venv="${ASHADE_PYRENDER_VENV:-$HOME/.cache/ashade/pyrender-venv}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
# pip warns that pyrender wants PyOpenGL 3.1.0: that is the pin this replaces.
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "maturin>=1.8,<2" patchelf \
    pyrender==0.1.45 "numpy<2" trimesh
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps PyOpenGL==3.1.7
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/ashade/target}"
(cd python && VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" maturin develop --quiet)
exec "$venv/bin/python" lab/pyrender_shadows.py "${1:-docs/bench}"
