#!/usr/bin/env python3
"""Writes assets/models/skinned.gltf: a skinned, animated arm, made from numbers alone.

    python3 lab/gltf-skinned.py [OUT]

A capsule from y = 0 to y = 2 (mesh space) on two joints: `shoulder` at the bottom and
`elbow` at y = 1, the weights blending from one to the other between y = 0.85 and 1.15
(smoothstep). The mesh's own node is translated by (5, 0, 0), which a skinned mesh ignores
(the glTF specification): a renderer that applies it draws nothing in view.

Bind pose: the shoulder node sits at (0, -1, 0), the elbow one unit above it, and the inverse
bind matrices are I and T(0, -1, 0), so the bind pose is the capsule moved down by 1.
Animation "bend", LINEAR over 2 s: the shoulder turns about +y by 0, 60 and 0 degrees at
t = 0, 1 and 2 s; the elbow about +z by 0, 120 and 0. At t = 0.5 s (30 deg, 60 deg) the tip,
mesh point (0, 2, 0), lies at (-sin60 cos30, cos60, sin60 sin30) = (-0.75, 0.5, 0.433): the
test in cli/tests/gltf.rs checks that by hand.
"""

import json
import math
import struct
import sys

import gltfbin


def capsule(cap_rings, body_rings, slices, radius=0.3, height=2.0):
    """Positions, normals and indices of a closed capsule along +y, CCW outward: two
    hemispheres of `cap_rings` rings, and a cylinder of `body_rings` between them (fine enough
    to bend smoothly)."""
    rows = []  # (latitude, centre height) per ring, bottom pole first
    for i in range(cap_rings + 1):
        rows.append((math.pi / 2 * (i / cap_rings - 1), radius))
    for i in range(1, body_rings):
        rows.append((0.0, radius + (height - 2 * radius) * i / body_rings))
    for i in range(cap_rings + 1):
        rows.append((math.pi / 2 * i / cap_rings, height - radius))
    pos, nrm, idx = [], [], []
    for i, (lat, centre) in enumerate(rows):
        # Exact at the poles, so the pole rows' copies are one point (a closed mesh).
        pole = i in (0, len(rows) - 1)
        cl, sl = (0.0, -1.0 if i == 0 else 1.0) if pole else (math.cos(lat), math.sin(lat))
        for j in range(slices + 1):
            phi = 2 * math.pi * (j % slices) / slices
            n = (cl * math.sin(phi), sl, cl * math.cos(phi))
            pos.append((radius * n[0], centre + radius * n[1], radius * n[2]))
            nrm.append(n)
    for i in range(len(rows) - 1):
        for j in range(slices):
            a, b = i * (slices + 1) + j, (i + 1) * (slices + 1) + j
            if i > 0:
                idx += [a, a + 1, b]
            if i < len(rows) - 2:
                idx += [a + 1, b + 1, b]
    return pos, nrm, idx


def smoothstep(e0, e1, x):
    t = min(max((x - e0) / (e1 - e0), 0.0), 1.0)
    return t * t * (3 - 2 * t)


def quat(axis, degrees):
    s, c = math.sin(math.radians(degrees) / 2), math.cos(math.radians(degrees) / 2)
    return [axis[0] * s, axis[1] * s, axis[2] * s, c]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "assets/models/skinned.gltf"
    buf = gltfbin.Buffer()
    floats = buf.floats
    pos, nrm, idx = capsule(12, 28, 32)
    weights = [(1 - smoothstep(0.85, 1.15, p[1]), smoothstep(0.85, 1.15, p[1]), 0.0, 0.0) for p in pos]
    joints = struct.pack(f"<{4 * len(pos)}H", *([0, 1, 0, 0] * len(pos)))
    primitive = {
        "attributes": {
            "POSITION": floats(pos, "VEC3", bounds=True),
            "NORMAL": floats(nrm, "VEC3"),
            "JOINTS_0": buf.accessor(joints, 5123, "VEC4", len(pos)),
            "WEIGHTS_0": floats(weights, "VEC4"),
        },
        "indices": buf.accessor(struct.pack(f"<{len(idx)}I", *idx), 5125, "SCALAR", len(idx)),
        "material": 0,
    }
    identity = [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0]
    down = identity[:12] + [0.0, -1.0, 0.0, 1.0]
    ibm = floats([identity, down], "MAT4")
    times = floats([(0.0,), (1.0,), (2.0,)], "SCALAR", bounds=True)
    shoulder = floats([quat((0, 1, 0), d) for d in (0, 60, 0)], "VEC4")
    elbow = floats([quat((0, 0, 1), d) for d in (0, 120, 0)], "VEC4")
    doc = {
        "asset": {"version": "2.0", "generator": "ashade lab/gltf-skinned.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 3]}],
        "nodes": [
            {"name": "arm", "mesh": 0, "skin": 0, "translation": [5.0, 0.0, 0.0]},
            {"name": "shoulder", "translation": [0.0, -1.0, 0.0], "children": [2]},
            {"name": "elbow", "translation": [0.0, 1.0, 0.0]},
            {"name": "camera", "camera": 0, "translation": [0.0, 0.0, 4.0]},
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.75, "znear": 0.1}}],
        "skins": [{"name": "arm rig", "joints": [1, 2], "inverseBindMatrices": ibm, "skeleton": 1}],
        "animations": [{
            "name": "bend",
            "samplers": [{"input": times, "output": shoulder}, {"input": times, "output": elbow}],
            "channels": [
                {"sampler": 0, "target": {"node": 1, "path": "rotation"}},
                {"sampler": 1, "target": {"node": 2, "path": "rotation"}},
            ],
        }],
        "meshes": [{"name": "arm", "primitives": [primitive]}],
        "materials": [{"name": "clay", "pbrMetallicRoughness": {
            "baseColorFactor": [0.8, 0.45, 0.3, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.45}}],
        **buf.json(),
    }
    with open(out, "w") as f:
        json.dump(doc, f)
        f.write("\n")


if __name__ == "__main__":
    main()
