#!/usr/bin/env python3
"""Writes assets/models/features.gltf: the glTF features ashade reads per pixel, in one scene.

    python3 lab/gltf-features.py [OUT]

A sphere with a normal map (a bump pattern, no TANGENT: MikkTSpace's are used), a
metallic-roughness map (metal bands, roughness rising down the sphere) and an occlusion map,
seen through its own camera behind a translucent blue pane (alphaMode BLEND). Everything is
made here, from numbers: no image or mesh of anyone else's. The README's gallery renders it.
"""

import json
import math
import struct
import sys
import zlib

import gltfbin


def png(width, height, pixel):
    """An RGBA8 PNG of `pixel(x, y) -> (r, g, b, a)`."""
    raw = b"".join(b"\x00" + bytes(c for x in range(width) for c in pixel(x, y)) for y in range(height))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")


def sphere(stacks, slices):
    """Positions, normals, texture coordinates (v = 0 at the top) and indices, CCW outward."""
    pos, uv, idx = [], [], []
    for i in range(stacks + 1):
        theta = math.pi * i / stacks
        # Exact at the poles and the seam, so the copies there are one point (a closed mesh).
        st, ct = (0.0, 1.0 - 2.0 * (i == stacks)) if i in (0, stacks) else (math.sin(theta), math.cos(theta))
        for j in range(slices + 1):
            phi = 2 * math.pi * (j % slices) / slices
            pos.append((st * math.sin(phi), ct, st * math.cos(phi)))
            uv.append((j / slices, i / stacks))
    for i in range(stacks):
        for j in range(slices):
            a, b = i * (slices + 1) + j, (i + 1) * (slices + 1) + j
            # The pole rows' vertices share one point: no triangle with two of them.
            if i > 0:
                idx += [a, b, a + 1]
            if i < stacks - 1:
                idx += [a + 1, b, b + 1]
    return pos, list(pos), uv, idx


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "assets/models/features.gltf"
    buf = gltfbin.Buffer()

    def mesh(pos, nrm, uv, idx, material):
        attributes = {"POSITION": buf.floats(pos, "VEC3", bounds=True), "NORMAL": buf.floats(nrm, "VEC3", bounds=True), "TEXCOORD_0": buf.floats(uv, "VEC2")}
        indices = buf.accessor(struct.pack(f"<{len(idx)}I", *idx), 5125, "SCALAR", len(idx))
        return {"primitives": [{"attributes": attributes, "indices": indices, "material": material}]}

    def bump(x, y):
        u, v = (x + 0.5) / 128, (y + 0.5) / 128
        n = (0.8 * math.sin(2 * math.pi * 32 * u), 0.8 * math.sin(2 * math.pi * 16 * v), 1.0)
        length = math.sqrt(sum(c * c for c in n))
        return tuple(round((c / length + 1) * 127.5) for c in n) + (255,)

    def metal_rough(x, y):
        metal = 170 if (x // 16) % 2 else 0
        return (255, round(110 + 90 * y / 63), metal, 255)

    def occlusion(x, y):
        ao = 255 - round(120 * math.exp(-(((y - 32) / 3.0) ** 2)))
        return (ao, ao, ao, 255)

    images = [png(128, 128, bump), png(64, 64, metal_rough), png(64, 64, occlusion)]
    image_json = []
    for data in images:
        image_json.append({"bufferView": buf.view(data), "mimeType": "image/png"})
    s = sphere(48, 96)
    pane = ([(-1.6, -1.2, 1.3), (0.1, -1.2, 1.3), (0.1, 1.2, 1.3), (-1.6, 1.2, 1.3)], [(0.0, 0.0, 1.0)] * 4,
            [(0, 1), (1, 1), (1, 0), (0, 0)], [0, 1, 2, 0, 2, 3])
    doc = {
        "asset": {"version": "2.0", "generator": "ashade lab/gltf-features.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0, "rotation": [0.0, math.sin(0.3), 0.0, math.cos(0.3)]},
            {"mesh": 1},
            {"camera": 0, "translation": [0.0, 0.3, 4.2], "rotation": [math.sin(-0.035), 0.0, 0.0, math.cos(-0.035)]},
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.62, "znear": 0.1}}],
        "meshes": [mesh(*s, 0), mesh(*pane, 1)],
        "materials": [
            {
                "name": "bumpy banded metal",
                "pbrMetallicRoughness": {
                    "baseColorFactor": [0.95, 0.7, 0.45, 1.0],
                    "metallicRoughnessTexture": {"index": 1},
                },
                "normalTexture": {"index": 0, "scale": 0.6},
                "occlusionTexture": {"index": 2},
            },
            {
                "name": "blue glass",
                "alphaMode": "BLEND",
                "doubleSided": True,
                "pbrMetallicRoughness": {"baseColorFactor": [0.25, 0.45, 0.95, 0.4], "metallicFactor": 0.0, "roughnessFactor": 0.3},
            },
        ],
        "images": image_json,
        "samplers": [{"magFilter": 9729, "minFilter": 9987}],
        "textures": [{"source": k, "sampler": 0} for k in range(3)],
        **buf.json(),
    }
    with open(out, "w") as f:
        json.dump(doc, f)
    print(f"{out}: {len(buf.bin)} bytes of buffer")


if __name__ == "__main__":
    main()
