"""ashade's shadow maps against pyrender's on one scene, map size and light, both on the
CPU's Mesa llvmpipe (ashade through lavapipe, pyrender through OSMesa), in one process with
the variants interleaved. Run by lab/pyrender-shadows.sh, which sets up its environment.

The scene is conform's sphere over a plane (src/conform/shadows.rs), the sphere one
icosphere mesh that both renderers draw. Each renderer's shadow is read the same way: a
pixel's visibility v = (on - a) / (off - a) from its frames with shadows on and off, a the
shadowed plane's level. Its mask v < 1/2 is held to the exact shadow, traced here in f64
against the true sphere and box-filtered over 4 x 4 points a pixel. Writes OUT/pyrender.md.
"""

import os
import statistics
import sys
import tempfile
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import numpy as np  # noqa: E402
import pyrender  # noqa: E402
import trimesh  # noqa: E402

import ashade  # noqa: E402

SIZE = 512
FRAMES = 21
MAP = 2048  # pyrender's fixed shadow map (SHADOW_TEX_SZ); ashade's default too
EYE, TARGET, FOV = np.array([0.0, 2.4, 4.4]), np.array([0.0, 0.4, 0.0]), 45.0
CENTRE, RADIUS, HALF = np.array([0.0, 0.9, 0.0]), 0.5, 2.0  # the sphere; the plane's half-side
TOWARD = np.array([0.4, 1.0, 0.3]) / np.linalg.norm([0.4, 1.0, 0.3])
ABOVE = np.array([1.0, 2.8, 0.7])  # the spot light, shining at the origin
INNER, OUTER = 25.0, 35.0


def frame_with_z(z, at):
    """A 4 x 4 pose whose z axis is `z` (unit), at `at`."""
    x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = x, np.cross(z, x), z, at
    return pose


def vec(v):
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def toml(case, obj):
    light = {
        "directional": f'type = "directional"\ndirection = {vec(TOWARD)}',
        "spot": f'type = "spot"\nposition = {vec(ABOVE)}\ndirection = {vec(-ABOVE)}\n'
        f"inner_cone = {INNER}\nouter_cone = {OUTER}",
    }[case]
    return f"""mode = "blinn-phong"
ambient = [0.1, 0.1, 0.1]
[output]
size = [{SIZE}, {SIZE}]
[shadows]
map = {MAP}
kernel = 3
[camera]
eye = {vec(EYE)}
target = {vec(TARGET)}
fov_y = {FOV}
[[light]]
{light}
color = [0.8, 0.8, 0.8]
[[object]]
mesh = "{obj}"
[[object]]
mesh = "plane"
scale = [{HALF}, 1.0, {HALF}]
"""


def pyrender_scene(case, sphere):
    s = pyrender.Scene(ambient_light=[0.1, 0.1, 0.1], bg_color=[0.0, 0.0, 0.0])
    grey = pyrender.MetallicRoughnessMaterial(baseColorFactor=[0.8, 0.8, 0.8, 1.0], metallicFactor=0.0, roughnessFactor=1.0)
    s.add(pyrender.Mesh.from_trimesh(sphere, material=grey))
    plane = trimesh.Trimesh([[-HALF, 0, HALF], [HALF, 0, HALF], [HALF, 0, -HALF], [-HALF, 0, -HALF]], [[0, 1, 2], [0, 2, 3]])
    s.add(pyrender.Mesh.from_trimesh(plane, material=grey))
    back = (EYE - TARGET) / np.linalg.norm(EYE - TARGET)
    s.add(pyrender.PerspectiveCamera(yfov=np.radians(FOV), aspectRatio=1.0, znear=0.1, zfar=100.0), pose=frame_with_z(back, EYE))
    if case == "directional":
        s.add(pyrender.DirectionalLight(intensity=3.0), pose=frame_with_z(TOWARD, np.zeros(3)))
        flag = pyrender.RenderFlags.SHADOWS_DIRECTIONAL
    else:
        light = pyrender.SpotLight(intensity=30.0, innerConeAngle=np.radians(INNER), outerConeAngle=np.radians(OUTER))
        s.add(light, pose=frame_with_z(ABOVE / np.linalg.norm(ABOVE), ABOVE))
        flag = pyrender.RenderFlags.SHADOWS_SPOT
    return s, flag


def exact(case, n=4):
    """Per pixel: the share of n x n points in the sphere's exact shadow, and whether all of
    them see the plane, lit (not the sphere, not the background, within a spot's inner cone)."""
    back = (EYE - TARGET) / np.linalg.norm(EYE - TARGET)
    right = np.cross([0.0, 1.0, 0.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    t = np.tan(np.radians(FOV) / 2)
    k = (np.arange(SIZE * n) + 0.5) / (SIZE * n)
    sx, sy = np.meshgrid((2 * k - 1) * t, (2 * k - 1) * t)
    d = sx[..., None] * right - sy[..., None] * up - back
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    along = -EYE[1] / d[..., 1]
    p = EYE + d * along[..., None]
    oc = EYE - CENTRE
    b = d @ oc
    disc = b * b - (oc @ oc - RADIUS**2)
    on_plane = (along > 0) & (np.abs(p[..., 0]) <= HALF) & (np.abs(p[..., 2]) <= HALF) & (disc < 0)
    if case == "directional":
        lit, to_light = np.ones(along.shape, bool), np.broadcast_to(TOWARD, p.shape)
    else:
        to_light = ABOVE - p
        to_light = to_light / np.linalg.norm(to_light, axis=-1, keepdims=True)
        # Within the inner cone: where both renderers light the plane in full.
        lit = -to_light @ (-ABOVE / np.linalg.norm(ABOVE)) > np.cos(np.radians(INNER))
    pc = p - CENTRE
    b = np.einsum("...i,...i", to_light, pc)
    shadowed = (b * b - (np.einsum("...i,...i", pc, pc) - RADIUS**2) > 0) & (b < 0)
    block = lambda a: a.reshape(SIZE, n, SIZE, n).mean(axis=(1, 3))  # noqa: E731
    return block(shadowed & on_plane), block(on_plane & lit) == 1.0


def mask(on, off, covered):
    """Visibility < 1/2 from luminances with shadows on and off, where `covered`."""
    lum = lambda c: c[..., :3] @ [0.2126, 0.7152, 0.0722]  # noqa: E731
    on, off = lum(on), lum(off)
    a = np.percentile(on[covered], 1)  # the plane in full shadow: its ambient alone
    return (on - a) < 0.5 * (off - a)


def score(mine, truth, eligible):
    """Wrong pixels, and the exact edge's length: shadowed pixels beside a lit one, both
    eligible."""
    wrong = int(((mine != truth) & eligible).sum())
    shadowed, lit = truth & eligible, ~truth & eligible
    beside = np.zeros_like(lit)
    beside[1:] |= lit[:-1]
    beside[:-1] |= lit[1:]
    beside[:, 1:] |= lit[:, :-1]
    beside[:, :-1] |= lit[:, 1:]
    return wrong, int((shadowed & beside).sum())


def main(out):
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=RADIUS)
    sphere.apply_translation(CENTRE)
    renderer = ashade.Renderer()
    tmp = tempfile.mkdtemp()
    obj = os.path.join(tmp, "sphere.obj")
    sphere.export(obj)
    gl = pyrender.OffscreenRenderer(SIZE, SIZE)
    rows = []
    for case in ["directional", "spot"]:
        path = os.path.join(tmp, f"{case}.toml")
        with open(path, "w") as f:
            f.write(toml(case, "sphere.obj"))
        scene = ashade.Scene.load(path)
        prs, flag = pyrender_scene(case, sphere)
        coverage, eligible = exact(case)
        truth = coverage >= 0.5
        to_linear = lambda c: (c.astype(np.float64) / 255.0) ** 2.2  # noqa: E731  pyrender's gamma
        images = {
            "ashade": [renderer.render(scene, float=True, shadows=s).color for s in (True, False)],
            "pyrender": [to_linear(gl.render(prs, flags=f)[0]) for f in (flag, pyrender.RenderFlags.NONE)],
        }
        times = {k: [] for k in ["ashade on", "ashade off", "pyrender on", "pyrender off"]}
        for _ in range(FRAMES):
            for shadows in (True, False):
                key = "on" if shadows else "off"
                t = time.perf_counter()
                renderer.render(scene, shadows=shadows)
                times[f"ashade {key}"].append(time.perf_counter() - t)
                t = time.perf_counter()
                gl.render(prs, flags=flag if shadows else pyrender.RenderFlags.NONE)
                times[f"pyrender {key}"].append(time.perf_counter() - t)
        for who in ["ashade", "pyrender"]:
            on, off = images[who]
            wrong, edge = score(mask(on, off, eligible), truth, eligible)
            med = {k: 1e3 * statistics.median(v[1:]) for k, v in times.items() if k.startswith(who)}
            rows.append((case, who, med[f"{who} on"], med[f"{who} off"], wrong, edge))
            print(f"{case} {who}: {rows[-1][2:]}", file=sys.stderr)
    gl.delete()
    write(out, rows, 2.0 * prs.scale / MAP)


def write(out, rows, pyrender_texel):
    lines = [
        "# ashade's shadow maps against pyrender's",
        "",
        "`bash lab/pyrender-shadows.sh docs/bench` (lab/pyrender_shadows.py): the sphere over a",
        f"plane of `conform`, {SIZE}², one icosphere mesh (subdivision 5) in both renderers, "
        f"{MAP}² maps and 3×3 PCF in both, on the 2-core machine's Mesa llvmpipe: ashade through "
        "lavapipe (Vulkan), pyrender through OSMesa (OpenGL). ashade's dev build, through `import ashade`.",
        f"Times are medians of {FRAMES - 1} frames a variant, the four variants interleaved in one process;",
        "each includes the readback to a numpy array (8-bit colour; pyrender reads depth too).",
        "",
        "A pixel is wrong where the renderer's shadow (visibility below 1/2, from its frames with",
        "shadows on and off) disagrees with the exact one (traced in f64 against the true sphere,",
        "box-filtered over 4×4 points a pixel; counted on the plane's pixels where it is lit, within",
        "a spot's inner cone). Wrong px per edge px divides them by the exact edge's length in",
        "pixels (its shadowed pixels beside a lit one): about how far the edge lies from the exact one.",
        "",
        "pyrender fits a distant light's map to twice the scene's diagonal, "
        f"{pyrender_texel * 1e3:.1f} mm a texel here; ashade fits it to the casters' bounds "
        "(docs/shadows.md). pyrender's filter is 3×3 bilinear compares, as ashade's 3×3 PCF of "
        "2×2 hardware compares; its bias is a depth offset of max(0.001·(1 − n·l), 0.0001) "
        "(over w), ashade's the receiver's own plane (docs/shadows.md).",
        "",
        "| light | renderer | ms, shadows on | ms, off | shadow cost | wrong px | edge px | wrong px per edge px |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for case, who, on, off, wrong, edge in rows:
        lines.append(f"| {case} | {who} | {on:.1f} | {off:.1f} | {on - off:+.1f} | {wrong} | {edge} | {wrong / max(edge, 1):.2f} |")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "pyrender.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {os.path.join(out, 'pyrender.md')}", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/bench")
