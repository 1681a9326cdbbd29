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


def read_png(path):
    """An 8-bit RGB, non-interlaced PNG (what ashade writes) as a (h, w, 3) uint8 array."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, width, height = 8, b"", 0, 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            assert (depth, colour, body[12]) == (8, 2, 0), "8-bit RGB, not interlaced"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw, stride = zlib.decompress(idat), width * 3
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
                a = row[x - 3] if x >= 3 else 0
                b, c = up[x], (up[x - 3] if x >= 3 else 0)
                if f == 1:
                    pred = a
                elif f == 3:
                    pred = (a + b) // 2
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                row[x] = (line[x] + pred) % 256
            out[y] = row
    return out.astype(np.uint8).reshape(height, width, 3)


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
    with pytest.raises(ashade.InvalidInput, match="fov_y"):
        ashade.Scene.load(bad)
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


def test_depth_is_the_exact_spheres_distance_along_the_view_axis(renderer):
    # 512 stacks: the tessellation lies within 1e-5 of the unit sphere.
    size = 64
    frame = renderer.render(ashade.Scene.lecture_sphere(512), size=(size, size), passes=("color", "depth"))
    assert frame.depth.shape == (size, size) and frame.depth.dtype == np.float32
    assert frame.color.shape == (size, size, 3)
    # The canonical camera: eye (0, 0, 3) looking down -z, 45° vertical field of view.
    t = np.tan(np.radians(22.5))
    x = (2 * (np.arange(size) + 0.5) / size - 1) * t
    dx, dy = np.meshgrid(x, -x)
    d = np.stack([dx, dy, -np.ones_like(dx)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    eye = np.array([0.0, 0.0, 3.0])
    b = d @ eye
    disc = b * b - (eye @ eye - 1.0)
    hit = disc > 0
    ray = -b - np.sqrt(np.where(hit, disc, 0))
    expected = ray * -d[..., 2]  # along the view axis
    # Interior pixels: rays well inside the outline, where the tessellation's sag (which
    # grazing rays magnify: 1.6e-5 at the rim) stays below 1e-5 of the distance.
    interior = disc > 0.15
    got = frame.depth.astype(np.float64)
    rel = np.abs(got[interior] - expected[interior]) / expected[interior]
    assert interior.sum() > 1000 and rel.max() < 1e-5, rel.max()
    assert np.isinf(frame.depth[~hit]).all(), "background is +inf"


def test_a_depth_pass_of_a_multisampled_frame_is_refused(renderer):
    with pytest.raises(ashade.Unsupported, match="multisampled"):
        renderer.render(ashade.Scene.lecture_sphere(8), samples=4, passes=("depth",))
    with pytest.raises(ashade.InvalidInput, match="expected one of"):
        renderer.render(ashade.Scene.lecture_sphere(8), passes=("normal",))


def test_every_stubbed_name_exists_and_every_exception_is_an_ashade_error():
    stub = (Path(ashade.__file__).parent / "__init__.pyi").read_text()
    for name in ashade.__all__:
        assert hasattr(ashade, name) and f"class {name}" in stub, name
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
    assert rss_mb() - before < 5.0
