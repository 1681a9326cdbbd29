"""ashade against pyrender on one sphere: per-render time of colour + depth, and the depth.

Both draw the same arrays (a UV sphere of 64 stacks and 128 slices, 16,128 triangles) at
512 x 512 through a 45° camera at (0, 0, 3), renders interleaved one by one. pyrender runs
on OpenGL through EGL (PYOPENGL_PLATFORM=egl; Mesa's llvmpipe on a machine without a GPU).

    PYOPENGL_PLATFORM=egl python python/bench/pyrender_vs.py [renders]

Needs ashade (built into this Python) and pyrender (pip install pyrender).
"""

import os
import statistics
import sys
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402
import pyrender  # noqa: E402
import trimesh  # noqa: E402

import ashade  # noqa: E402


def uv_sphere(stacks, slices):
    theta = np.linspace(0, np.pi, stacks + 1)
    phi = np.linspace(0, 2 * np.pi, slices + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    v = np.stack([np.sin(t) * np.cos(p), np.cos(t), -np.sin(t) * np.sin(p)], axis=-1).reshape(-1, 3)
    faces = []
    row = slices + 1
    for i in range(stacks):
        for j in range(slices):
            a, b = i * row + j, (i + 1) * row + j
            if i > 0:
                faces.append([a, b, a + 1])
            if i < stacks - 1:
                faces.append([a + 1, b, b + 1])
    return v, np.array(faces)


def main(renders):
    size, eye = 512, np.array([0.0, 0.0, 3.0])
    v, f = uv_sphere(64, 128)
    r = ashade.Renderer()
    scene = ashade.Scene(
        [ashade.Object(ashade.Mesh(v, f, normals=v), mode="phong")],
        camera=ashade.Camera.look_at(eye=tuple(eye), target=(0, 0, 0)),
        size=(size, size),
    )
    tm = trimesh.Trimesh(vertices=v, faces=f, vertex_normals=v, process=False)
    ps = pyrender.Scene(ambient_light=[0.1, 0.1, 0.1])
    ps.add(pyrender.Mesh.from_trimesh(tm, smooth=True))
    pose = np.eye(4)
    pose[:3, 3] = eye
    ps.add(pyrender.PerspectiveCamera(yfov=np.radians(45.0), aspectRatio=1.0, znear=0.1, zfar=100.0), pose=pose)
    light = np.eye(4)
    light[:3, :3] = trimesh.geometry.align_vectors([0, 0, 1], [1, 1, 1])[:3, :3]
    ps.add(pyrender.DirectionalLight(color=[1, 1, 1], intensity=2.0), pose=light)
    gl = pyrender.OffscreenRenderer(size, size)
    times = {"ashade": [], "pyrender": []}
    for k in range(renders + 10):
        t0 = time.perf_counter()
        a = r.render(scene, passes=("color", "depth"))
        t1 = time.perf_counter()
        color, depth = gl.render(ps)
        t2 = time.perf_counter()
        if k >= 10:
            times["ashade"].append(t1 - t0)
            times["pyrender"].append(t2 - t1)
    ma, mp = statistics.median(times["ashade"]), statistics.median(times["pyrender"])
    print(f"ashade on {r.device}; pyrender {pyrender.__version__} on EGL; {renders} renders each, interleaved\n")
    print("| renderer | colour + depth, 512², median | ")
    print("|---|---|")
    print(f"| ashade (Phong, per pixel) | {ma * 1e3:.2f} ms |")
    print(f"| pyrender (its PBR shader) | {mp * 1e3:.2f} ms |")
    print(f"\npyrender / ashade: {mp / ma:.2f}x")
    both = np.isfinite(a.depth) & (depth > 0)
    # Off the outline: a pixel whose four neighbours both renderers cover too.
    inner = both.copy()
    for axis in (0, 1):
        for shift in (1, -1):
            inner &= np.roll(both, shift, axis=axis)
    diff = np.abs(a.depth[inner] - depth[inner]) / a.depth[inner]
    print(f"depth off the outline ({inner.sum()} px): relative difference median {np.median(diff):.1e}, "
          f"largest {diff.max():.1e}")
    print(f"covered pixels: ashade {np.isfinite(a.depth).sum()}, pyrender {(depth > 0).sum()}; "
          f"background: ashade +inf, pyrender 0")
    print(f"colour: mean over the sphere ashade {a.color[both].mean():.1f}, pyrender {color[both].mean():.1f} "
          f"(different shading models and light units)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100)
