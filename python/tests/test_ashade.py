"""The Python API against the command line: the same pixels, the same errors, the GIL
released while the device works, and a silent validation layer."""

import os
import struct
import subprocess
import threading
import zlib
from pathlib import Path

import numpy as np
import pytest

import ashade

ROOT = Path(__file__).resolve().parents[2]
BIN = os.environ.get("ASHADE_BIN", str(Path.home() / ".cache/ashade/target/debug/ashade"))


def png_rows(path):
    """A non-interlaced PNG's (bit depth, colour type) and its unfiltered rows, as a (height,
    bytes per row) int32 array."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat = 8, b""
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            assert body[12] == 0, "not interlaced"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    bpp = {(8, 2): 3, (16, 0): 2}[(depth, colour)]
    raw, stride = zlib.decompress(idat), width * bpp
    out = np.zeros((height, stride), dtype=np.int32)
    for y in range(height):
        f, line = raw[y * (stride + 1)], np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        up = out[y - 1] if y else np.zeros(stride, np.int32)
        if f == 0:
            out[y] = line
        elif f == 2:
            out[y] = (line + up) % 256
        else:  # Sub, Average and Paeth depend on the pixel to the left: one at a time.
            row = np.zeros(stride, np.int32)
            for x in range(stride):
                a = row[x - bpp] if x >= bpp else 0
                b, c = up[x], (up[x - bpp] if x >= bpp else 0)
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = [0, a, b, (a + b) // 2, a if pa <= pb and pa <= pc else (b if pb <= pc else c)][f]
                row[x] = (line[x] + pred) % 256
            out[y] = row
    return (depth, colour), out


def read_png(path):
    """An 8-bit RGB PNG (what ashade writes) as a (h, w, 3) uint8 array."""
    kind, rows = png_rows(path)
    assert kind == (8, 2), "8-bit RGB"
    return rows.astype(np.uint8).reshape(rows.shape[0], -1, 3)


def read_png16(path):
    """A 16-bit greyscale PNG (the id pass) as a (h, w) uint16 array."""
    kind, rows = png_rows(path)
    assert kind == (16, 0), "16-bit grey"
    return (rows[:, 0::2] * 256 + rows[:, 1::2]).astype(np.uint16)


@pytest.fixture(scope="module")
def renderer():
    r = ashade.Renderer(validation=True)
    yield r
    assert r.validation_messages() == (0, 0)


def test_the_default_scene_is_the_command_lines_image(renderer, tmp_path):
    frame = renderer.render(ashade.Scene.lecture_sphere(64), size=(96, 64))
    assert frame.color.shape == (64, 96, 3) and frame.color.dtype == np.uint8
    png = tmp_path / "cli.png"
    subprocess.run([BIN, "render", "--size", "96x64", "-o", str(png)], check=True, capture_output=True)
    assert np.array_equal(frame.color, read_png(png))


def test_modes_and_files_render(renderer):
    sphere = ashade.Scene.lecture_sphere(32)
    flat = renderer.render(sphere, size=(64, 64), mode="flat").color
    phong = renderer.render(sphere, size=(64, 64), mode="phong").color
    assert (flat != phong).any(), "the mode reaches the renderer"
    assert sphere.size == (512, 512), "render changes a copy, not the scene"
    spot = ashade.Scene.load(ROOT / "assets/models/spot/spot.glb")
    assert spot.triangles == 5856
    image = renderer.render(spot, size=(64, 64)).color
    assert image.reshape(-1, 3).any(axis=1).sum() > 500, "the glTF cow is in view"


def test_errors_are_ashade_errors_with_the_command_lines_message(renderer, tmp_path):
    with pytest.raises(ashade.InvalidInput, match="missing.toml"):
        ashade.Scene.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 400.0\n[[object]]\nmesh = "sphere"\n')
    with pytest.raises(ashade.InvalidInput, match="fov_y") as raised:
        ashade.Scene.load(bad)
    # The exception carries the very line the command line prints, and the command exits 2.
    cli = subprocess.run([BIN, "render", "-o", str(tmp_path / "bad.png"), str(bad)], capture_output=True, text=True)
    assert cli.returncode == 2 and str(raised.value) in cli.stderr, (str(raised.value), cli.stderr)
    assert not (tmp_path / "bad.png").exists()
    with pytest.raises(ashade.InvalidInput, match="gooch"):
        renderer.render(ashade.Scene.lecture_sphere(8), mode="nope")
    with pytest.raises(ashade.InvalidInput, match="output size"):
        renderer.render(ashade.Scene.lecture_sphere(8), size=(0, 10))


def test_the_gil_is_released_while_the_device_renders(renderer):
    import time

    scene, span, ticks = ashade.Scene.lecture_sphere(128), [], []
    done = threading.Event()

    def work():
        t0 = time.perf_counter()
        renderer.render(scene, size=(512, 512), mode="phong")
        span.extend([t0, time.perf_counter()])
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
    t.join()
    # Held through the render, the GIL would keep this loop from running inside the middle
    # of the render's span; released, it keeps ticking there.
    t0, t1 = span
    inside = [x for x in ticks if t0 + 0.1 * (t1 - t0) < x < t1 - 0.1 * (t1 - t0)]
    assert len(inside) > 100, (len(inside), t1 - t0)


def sphere_rays(size):
    """The canonical camera's (eye (0, 0, 3) looking down -z, 45° high) unit rays through the
    pixel centres, and their hits on the exact unit sphere: (directions, distances, hit
    mask, discriminant)."""
    t = np.tan(np.radians(22.5))
    x = (2 * (np.arange(size) + 0.5) / size - 1) * t
    dx, dy = np.meshgrid(x, -x)
    d = np.stack([dx, dy, -np.ones_like(dx)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    eye = np.array([0.0, 0.0, 3.0])
    b = d @ eye
    disc = b * b - (eye @ eye - 1.0)
    return d, -b - np.sqrt(np.where(disc > 0, disc, 0)), disc > 0, disc


def test_depth_is_the_exact_spheres_distance_along_the_view_axis(renderer):
    # 512 stacks: the tessellation lies within 1e-5 of the unit sphere.
    size = 64
    frame = renderer.render(ashade.Scene.lecture_sphere(512), size=(size, size), passes=("color", "depth"))
    assert frame.depth.shape == (size, size) and frame.depth.dtype == np.float32
    assert frame.color.shape == (size, size, 3)
    d, ray, hit, disc = sphere_rays(size)
    expected = ray * -d[..., 2]  # along the view axis
    # Interior pixels: rays well inside the outline, where the tessellation's sag (which
    # grazing rays magnify: 1.6e-5 at the rim) stays below 1e-5 of the distance.
    interior = disc > 0.15
    got = frame.depth.astype(np.float64)
    rel = np.abs(got[interior] - expected[interior]) / expected[interior]
    assert interior.sum() > 1000 and rel.max() < 1e-5, rel.max()
    assert np.isinf(frame.depth[~hit]).all(), "background is +inf"


def test_normals_and_ray_depth_are_the_exact_spheres(renderer):
    size = 64
    frame = renderer.render(
        ashade.Scene.lecture_sphere(512), size=(size, size), mode="phong", passes=("normal", "depth-ray")
    )
    assert frame.color is None and frame.depth is None
    d, ray, hit, disc = sphere_rays(size)
    exact = np.array([0.0, 0.0, 3.0]) + d * ray[..., None]  # the hit point is its own normal
    interior = disc > 0.15
    err = np.linalg.norm(frame.normal.astype(np.float64) - exact, axis=-1)
    assert err[interior].max() < 5e-5, err[interior].max()
    assert (frame.normal[~hit] == 0).all(), "background normal is 0"
    rel = np.abs(frame.depth_ray[interior] - ray[interior]) / ray[interior]
    assert rel.max() < 1e-5, rel.max()
    assert np.isinf(frame.depth_ray[~hit]).all()


def test_an_off_centre_intrinsic_camera_sees_the_exact_sphere_along_opencv_rays(renderer):
    # OpenCV pose: camera at (0.3, -0.2, 3) looking down world -z, image y along world -y.
    w, h, fx, fy, cx, cy = 64, 48, 60.0, 56.0, 41.0, 19.5
    pose = np.array([[1, 0, 0, 0.3], [0, -1, 0, -0.2], [0, 0, -1, 3.0], [0, 0, 0, 1]], dtype=np.float64)
    cam = ashade.Camera.intrinsics(fx, fy, cx, cy, size=(w, h), pose=pose)
    frame = renderer.render(ashade.Scene.lecture_sphere(512), size=(w, h), camera=cam, passes=("depth-ray", "color"))
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    rays = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], axis=-1) @ pose[:3, :3].T
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    eye = pose[:3, 3]
    b = rays @ eye
    disc = b * b - (eye @ eye - 1.0)
    interior = disc > 0.15
    exact = -b - np.sqrt(np.where(disc > 0, disc, 0))
    rel = np.abs(frame.depth_ray[interior] - exact[interior]) / exact[interior]
    assert interior.sum() > 500 and rel.max() < 1e-5, rel.max()
    assert np.isinf(frame.depth_ray[disc < -0.05]).all()
    # Centred intrinsics of the 45° camera give the canonical image.
    f = h / 2 / np.tan(np.radians(22.5))
    centred = ashade.Camera.intrinsics(f, f, w / 2, h / 2, size=(w, h), pose=pose)
    canonical = ashade.Camera.look_at(eye=tuple(eye), target=(0.3, -0.2, 0.0))
    a = renderer.render(ashade.Scene.lecture_sphere(64), size=(w, h), camera=centred).color
    c = renderer.render(ashade.Scene.lecture_sphere(64), size=(w, h), camera=canonical).color
    assert ashade.compare(a, c)["max"] <= 1 / 255


def two_squares():
    """Two unit squares side by side in z = 0 (ids 0 and 1) under an orthographic camera
    whose pixel centres never fall on an edge: every pixel's id is known exactly."""
    quad = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    left = ashade.Object(ashade.Mesh(quad + [-1.3, -0.5, 0], faces), color=(0.2, 0.6, 0.9))
    right = ashade.Object(ashade.Mesh(quad + [0.3, -0.5, 0], faces, name="right"), mode="phong")
    camera = ashade.Camera.orthographic(eye=(0, 0, 5), target=(0, 0, 0), half_height=1.0)
    return ashade.Scene([left, right], camera=camera, size=(40, 20))


def test_ids_are_exact_on_two_objects_and_every_pass_has_its_shape_and_dtype(renderer):
    scene = two_squares()
    assert scene.objects == ["mesh", "right"]
    f = renderer.render(scene, passes=("color", "depth", "depth-ray", "normal", "id"))
    assert f.color.shape == (20, 40, 3) and f.color.dtype == np.uint8
    for a in (f.depth, f.depth_ray):
        assert a.shape == (20, 40) and a.dtype == np.float32
    assert f.normal.shape == (20, 40, 3) and f.normal.dtype == np.float32
    assert f.id.shape == (20, 40) and f.id.dtype == np.uint32
    # Pixel centres: x = (i + 0.5) / 10 - 2, y = 1 - (j + 0.5) / 10.
    x = (np.arange(40) + 0.5) / 10 - 2
    y = 1 - (np.arange(20) + 0.5) / 10
    X, Y = np.meshgrid(x, y)
    inside_y = np.abs(Y) < 0.5
    want = np.full((20, 40), 2**32 - 1, dtype=np.uint32)
    want[inside_y & (X > -1.3) & (X < -0.3)] = 0
    want[inside_y & (X > 0.3) & (X < 1.3)] = 1
    assert np.array_equal(f.id, want)
    drawn = want != 2**32 - 1
    assert np.allclose(f.normal[drawn], [0, 0, 1]) and np.allclose(f.depth[drawn], 5.0)
    assert np.isinf(f.depth[~drawn]).all()
    f32 = renderer.render(scene, float=True)
    assert f32.color.dtype == np.float32 and f32.color.shape == (20, 40, 3)
    # At 4 samples: the same squares' ids inside, one sample's on the edges (the background
    # or the square there), normals resolved and unit length.
    m = renderer.render(scene, samples=4, passes=("depth", "normal", "id"))
    edge = np.zeros_like(drawn)
    for axis in (0, 1):
        for shift in (1, -1):
            edge |= np.roll(drawn, shift, axis=axis) != drawn
    assert np.array_equal(m.id[~edge], want[~edge])
    assert np.isin(m.id[edge], [0, 1, 2**32 - 1]).all()
    assert np.allclose(m.normal[m.id != 2**32 - 1], [0, 0, 1])
    assert np.allclose(m.depth[~edge & drawn], 5.0)


def test_float_colour_is_the_command_lines_float_pass(renderer, tmp_path):
    import OpenEXR

    png = tmp_path / "f.png"
    subprocess.run([BIN, "render", "--size", "48x32", "--mode", "phong", "--float", "-o", str(png)], check=True)
    with OpenEXR.File(str(tmp_path / "f.exr")) as exr:
        cli = exr.channels()["RGB"].pixels  # R, G and B, joined by OpenEXR's module
    frame = renderer.render(ashade.Scene.lecture_sphere(64), size=(48, 32), mode="phong", float=True)
    assert cli.dtype == np.float32 and np.array_equal(frame.color, cli)
    assert frame.color.max() > 1.0, "unclamped: the highlight adds to the diffuse"


def test_the_command_lines_pass_files_hold_the_arrays(renderer, tmp_path):
    import OpenEXR

    png = tmp_path / "p.png"
    subprocess.run([BIN, "render", "--size", "40x24", "--passes", "depth,normal,id", "-o", str(png)], check=True)
    frame = renderer.render(ashade.Scene.lecture_sphere(64), size=(40, 24), passes=("depth", "normal", "id"))
    with OpenEXR.File(str(tmp_path / "p-depth.exr")) as exr:
        assert np.array_equal(exr.channels()["Z"].pixels, frame.depth)
    with OpenEXR.File(str(tmp_path / "p-normal.exr")) as exr:
        assert np.array_equal(exr.channels()["RGB"].pixels, frame.normal)
    ids = read_png16(tmp_path / "p-id.png")
    assert np.array_equal(ids, np.minimum(frame.id, 65535))


def test_every_exception_kind_from_bad_arrays_scenes_and_sample_counts(renderer):
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float32)
    with pytest.raises(ashade.InvalidInput, match="non-finite"):
        ashade.Mesh(np.array([[0, 0, 0], [1, np.nan, 0], [0, 1, 0]]), [0, 1, 2])
    with pytest.raises(ashade.InvalidInput, match=r"shape \[3, 2\]"):
        ashade.Mesh(tri[:, :2], [0, 1, 2])
    with pytest.raises(ashade.InvalidInput, match="3 is not a vertex"):
        ashade.Mesh(tri, [0, 1, 3])
    with pytest.raises(ashade.InvalidInput, match="-1 is not a vertex"):
        ashade.Mesh(tri, [[0, 1, -1]])
    with pytest.raises(ashade.InvalidInput, match="not an array"):
        ashade.Mesh("positions", [0, 1, 2])
    with pytest.raises(ashade.InvalidInput, match="each must be"):
        ashade.Scene([tri])
    with pytest.raises(ashade.InvalidInput, match="camera up"):
        ashade.Camera.look_at(eye=(0, 0, 3), target=(0, 0, 0), up=(0, 0, 1))
    with pytest.raises(ashade.Unsupported, match="64 samples"):
        renderer.render(ashade.Scene.lecture_sphere(8), samples=64)
    with pytest.raises(ashade.InvalidInput, match="expected one of"):
        renderer.render(ashade.Scene.lecture_sphere(8), passes=("albedo",))


def test_a_scene_from_arrays_is_the_same_scene_from_a_file(renderer, tmp_path):
    # The OBJ's vertices and faces, given as arrays: the very pixels of loading the file.
    path = ROOT / "assets/models/teapot.obj"
    v, f = [], []
    for line in path.read_text().splitlines():
        parts = line.split()
        if parts[:1] == ["v"]:
            v.append([float(p) for p in parts[1:4]])
        elif parts[:1] == ["f"]:
            f.append([int(p.split("/")[0]) - 1 for p in parts[1:4]])
    loaded = ashade.Scene.load(path)
    if loaded.triangles != len(f):
        pytest.fail(f"teapot.obj: {loaded.triangles} triangles loaded, {len(f)} faces read")
    mesh = ashade.Mesh(np.array(v), np.array(f))
    made = ashade.Scene([mesh], size=(64, 64))
    a = renderer.render(made, mode="gouraud").color
    b = renderer.render(loaded, size=(64, 64), mode="gouraud").color
    assert np.array_equal(a, b)
    assert a.reshape(-1, 3).any(axis=1).sum() > 500


def test_vertex_colours_multiply_the_material_colour(renderer):
    # c = c_r (c_a + c_l max(0, n.l)) is linear in c_r: colours of 0.5 halve every channel
    # (within a step of rounding each way), and pure red leaves green and blue dark.
    v, f = [], []
    for line in (ROOT / "assets/models/teapot.obj").read_text().splitlines():
        parts = line.split()
        if parts[:1] == ["v"]:
            v.append([float(p) for p in parts[1:4]])
        elif parts[:1] == ["f"]:
            f.append([int(p.split("/")[0]) - 1 for p in parts[1:4]])
    v = np.array(v)
    plain = renderer.render(ashade.Scene([ashade.Mesh(v, np.array(f))], size=(64, 64)), mode="gouraud")
    plain = plain.color.astype(int)

    def coloured(rgb):
        mesh = ashade.Mesh(v, np.array(f), colors=np.tile(rgb, (len(v), 1)))
        return renderer.render(ashade.Scene([mesh], size=(64, 64)), mode="gouraud").color.astype(int)

    lit = plain.sum(axis=2) > 0
    assert lit.sum() > 500
    assert np.abs(coloured([0.5, 0.5, 0.5]) - plain / 2.0)[lit].max() <= 1.0
    red = coloured([1.0, 0.0, 0.0])
    assert np.array_equal(red[..., 0], plain[..., 0]) and not red[..., 1:].any()
    with pytest.raises(ashade.InvalidInput, match="colour"):
        ashade.Mesh(v, np.array(f), colors=np.full((len(v), 3), -1.0))
    with pytest.raises(ashade.InvalidInput, match="colors: 2 for"):
        ashade.Mesh(v, np.array(f), colors=np.ones((2, 3)))


def test_renders_of_one_scene_reuse_its_buffers_and_follow_its_camera(renderer):
    scene = ashade.Scene.lecture_sphere(32)
    first = renderer.render(scene, size=(48, 48)).color
    other = renderer.render(ashade.Scene.lecture_sphere(8), size=(48, 48)).color
    assert (first != other).any()
    side = ashade.Camera.look_at(eye=(3, 0, 0), target=(0, 0, 0))
    turned = renderer.render(scene, size=(48, 48), camera=side).color
    assert (turned != first).any(), "the camera reaches the reused scene"
    assert np.array_equal(renderer.render(scene.with_camera(side), size=(48, 48)).color, turned)
    assert np.array_equal(renderer.render(scene, size=(48, 48)).color, first)


def test_mesh_from_trimesh():
    trimesh = pytest.importorskip("trimesh", reason="trimesh is not installed (make test installs it)")
    m = ashade.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2))
    assert (m.vertices, m.triangles) == (162, 320)


def test_compare_and_conform():
    a = np.zeros((8, 8, 3), np.uint8)
    b = a.copy()
    b[0, 0] = 255
    stats = ashade.compare(a, b)
    assert stats["max"] == 1.0 and ashade.compare(a, a)["rmse"] == 0.0
    with pytest.raises(ashade.InvalidInput, match="expected"):
        ashade.compare(a, b[:4])
    results = ashade.conform(filter="matrix.flat.sphere.distant.1x")
    assert [r["status"] for r in results] == ["Pass"], results


def test_every_stubbed_name_exists_and_every_exception_is_an_ashade_error():
    stub = (Path(ashade.__file__).parent / "__init__.pyi").read_text()
    for name in ashade.__all__:
        assert hasattr(ashade, name) and (f"class {name}" in stub or f"def {name}(" in stub), name
    for e in (ashade.InvalidInput, ashade.DeviceError, ashade.Unsupported):
        assert issubclass(e, ashade.Error)
    with pytest.raises(ashade.DeviceError, match="device"):
        ashade.Renderer(device="no such device")


def test_two_thousand_renders_grow_resident_memory_by_less_than_5_mb(renderer):
    def rss_mb():
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024

    scene = ashade.Scene.lecture_sphere(8)
    for _ in range(50):  # pipelines, targets and allocator blocks made once, first
        renderer.render(scene, size=(32, 32))
    before = rss_mb()
    for _ in range(2000):
        frame = renderer.render(scene, size=(32, 32))
    assert frame.color.shape == (32, 32, 3)
    growth = rss_mb() - before
    print(f"resident memory over 2,000 renders: {growth:+.2f} MB")
    assert growth < 5.0


def test_the_readme_example_runs(tmp_path, monkeypatch):
    pytest.importorskip("trimesh", reason="trimesh is not installed (make test installs it)")
    readme = (ROOT / "README.md").read_text()
    code = readme.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    color, depth = np.load(tmp_path / "color.npy"), np.load(tmp_path / "depth.npy")
    assert color.shape == (480, 640, 3) and depth.dtype == np.float32
    assert np.isfinite(depth).sum() > 10000, "the icosphere is in view"


def batch_folder(tmp_path):
    """The teapot, a broken OBJ and a manifest of 5 items (one bad) with two modes."""
    (tmp_path / "teapot.obj").write_bytes((ROOT / "assets/models/teapot.obj").read_bytes())
    (tmp_path / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    lines = ['{"defaults": {"size": [48, 32], "modes": ["flat", "gooch"], "views": 2}}']
    lines += [f'{{"asset": "teapot.obj", "name": "t{k}"}}' for k in range(4)]
    lines.insert(3, '{"asset": "bad.obj"}')
    (tmp_path / "m.jsonl").write_text("\n".join(lines) + "\n")
    return tmp_path / "m.jsonl"


def same_batches(a_dir, a_records, b_dir, b_records):
    """Records equal but for timings and folders, and every output byte for byte."""
    def plain(records, folder):
        out = []
        for r in sorted(records, key=lambda r: r["item"]):
            r = {k: v for k, v in r.items() if k != "seconds"}
            if "error" in r:
                r["error"] = r["error"].replace(str(folder), "")
            out.append(r)
        return out

    assert plain(a_records, a_dir) == plain(b_records, b_dir)
    for r in a_records:
        for o in r.get("outputs", []):
            assert (a_dir / "out" / o).read_bytes() == (b_dir / "out" / o).read_bytes(), o


def read_records(path):
    import json

    return [json.loads(line) for line in Path(path).read_text().splitlines()]


def test_a_batch_from_python_is_the_command_lines(renderer, tmp_path):
    cli, py = tmp_path / "cli", tmp_path / "py"
    cli.mkdir(), py.mkdir()
    mc, mp = batch_folder(cli), batch_folder(py)
    run = subprocess.run([BIN, "batch", str(mc), "--out", str(cli / "out"), "-q"], capture_output=True)
    assert run.returncode == 4, run.stderr
    s = renderer.batch(mp, out=py / "out")
    assert (s["items"], s["ok"], s["failed"], s["skipped"]) == (5, 4, 1, 0)
    same_batches(cli, read_records(cli / "out/records.jsonl"), py, read_records(py / "out/records.jsonl"))
    assert renderer.batch(mp, out=py / "out")["skipped"] == 4, "a rerun skips what is done"
    assert ashade.manifest_items(mp) == ["t0", "t1", "bad", "t2", "t3"]


def test_ray_with_two_actors_equals_a_serial_batch(tmp_path):
    ray = pytest.importorskip("ray", reason="Ray cannot be installed here (make test installs it)")
    import ashade.ray

    serial, pooled = tmp_path / "serial", tmp_path / "ray"
    serial.mkdir(), pooled.mkdir()
    ms, mr = batch_folder(serial), batch_folder(pooled)
    subprocess.run([BIN, "batch", str(ms), "--out", str(serial / "out"), "-q"], capture_output=True)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        records = ashade.ray.run(mr, out=pooled / "out", actors=2, chunk=1)
    finally:
        ray.shutdown()
    assert [r["status"] for r in records] == ["ok", "ok", "failed", "ok", "ok"]
    assert len(list((pooled / "out").glob("records-ray-*.jsonl"))) == 2, "both actors worked"
    same_batches(serial, read_records(serial / "out/records.jsonl"), pooled, records)


def budgeted_scene(tmp_path, budget_line):
    text = (ROOT / "assets/scenes/lecture-sphere.toml").read_text().replace("[output]\n", "[output]\n" + budget_line)
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_a_scenes_budget_gives_the_command_lines_image(renderer, tmp_path):
    """A file's max_error is followed from Python as by `ashade render`: the same choice,
    the same pixels; `max_error=` over the file's is the same as the file saying it."""
    path = budgeted_scene(tmp_path, "max_error = 0.02\n")
    out = tmp_path / "cli.png"
    subprocess.run([BIN, "render", "--quiet", "--mode", "phong", "-o", str(out), str(path)], check=True)
    scene = ashade.Scene.load(path)
    frame = renderer.render(scene, mode="phong")
    assert np.array_equal(frame.color, read_png(out))
    plain = ashade.Scene.load(budgeted_scene(tmp_path, ""))
    asked = renderer.render(plain, mode="phong", max_error=0.02)
    assert np.array_equal(asked.color, frame.color)
    plan = renderer.plan(scene, mode="phong")
    assert plan["budget"] is not None and plan["triangles"] < scene.triangles
    assert renderer.plan(plain, mode="phong")["budget"] is None


def test_shadows_from_python_are_the_command_lines(renderer, tmp_path):
    """A scene file's shadows, and shadows=/shadow_map= over a scene without them, give
    `ashade render`'s pixels; shadows=False draws none, and the plan says what each builds."""
    scene_file = ROOT / "assets/scenes/shadows.toml"
    out = tmp_path / "cli.png"
    subprocess.run([BIN, "render", "--quiet", "--size", "96x96", "--shadow-map", "512", "-o", str(out), str(scene_file)], check=True)
    scene = ashade.Scene.load(scene_file)
    shadowed = renderer.render(scene, size=(96, 96), shadow_map=512)
    assert np.array_equal(shadowed.color, read_png(out))
    unshadowed = renderer.render(scene, size=(96, 96), shadows=False)
    assert np.count_nonzero(np.any(unshadowed.color != shadowed.color, axis=2)) > 200
    assert "shadow pass" in renderer.plan(scene, size=(96, 96))["text"]
    assert "shadow" not in renderer.plan(scene, size=(96, 96), shadows=False)["text"]
    # Under an error budget the budget chooses the maps, from Python as on the command line.
    with pytest.raises(ashade.InvalidInput, match="shadow_map.*max_error"):
        renderer.render(scene, size=(96, 96), shadow_map=512, max_error=0.01)
    budgeted = renderer.plan(scene, size=(96, 96), max_error=0.01)
    assert "shadows:" in budgeted["budget"] and "maps" in budgeted["budget"]


def test_a_budgeted_obj_gives_the_command_lines_image(renderer, tmp_path):
    """An OBJ's levels of detail, measured on thumbnails first, are chosen alike from Python
    and by `ashade render`: the same pixels, fewer triangles than the full mesh."""
    (tmp_path / "teapot.obj").write_bytes((ROOT / "assets/models/teapot.obj").read_bytes())
    path = tmp_path / "scene.toml"
    path.write_text(
        '[output]\nsize = [96, 96]\nmax_error = 0.03\n[camera]\neye = [0, 1, 6]\ntarget = [0, 0.5, 0]\n'
        '[[light]]\ntype = "directional"\ndirection = [1, 1, 1]\n[[object]]\nmesh = "teapot.obj"\n'
    )
    out = tmp_path / "cli.png"
    subprocess.run([BIN, "render", "--quiet", "--mode", "gouraud", "-o", str(out), str(path)], check=True)
    scene = ashade.Scene.load(path)
    assert np.array_equal(renderer.render(scene, mode="gouraud").color, read_png(out))
    assert renderer.plan(scene, mode="gouraud")["triangles"] < scene.triangles


def test_the_plan_is_the_command_lines_explain(renderer):
    """Renderer.plan holds what `ashade render --explain` prints: 16 B a vertex with oct16 is
    not asked here, so position + normal in f32, 24 B; two descriptor sets, one per slot."""
    scene = ashade.Scene.lecture_sphere(16)
    plan = renderer.plan(scene, mode="phong", passes=["color", "normal"])
    assert len(plan["pipelines"]) == 1 and "24 bytes per vertex" in plan["text"]
    assert plan["descriptor_sets"] == 2
    assert any("normal attachment" in t["what"] for t in plan["targets"])
    explained = subprocess.run(
        [BIN, "render", "--explain", "--mode", "phong", "--tessellation", "16", "--passes", "color,normal"],
        check=True, capture_output=True, text=True,
    ).stdout
    assert plan["text"] in explained
