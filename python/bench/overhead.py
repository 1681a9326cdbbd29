"""The Python binding's cost per render, against the renderer's own per-frame work.

For each configuration, renders of one scene (prepared once, then reused) are timed around
`Renderer.render` (the Python caller's view: arguments, the draw, the arrays) and compared with
the same call's "frame on the device" + "readback" stages, which is what the command line's
draw spends per frame. Configurations are interleaved render by render. Prints a Markdown
table of medians.

    python python/bench/overhead.py [renders]
"""

import statistics
import sys
import time

import ashade

CONFIGS = [
    ("512x512, color", (512, 512), ("color",)),
    ("512x512, color + depth", (512, 512), ("color", "depth")),
    ("512x512, color + depth + normal + id", (512, 512), ("color", "depth", "normal", "id")),
    ("64x64, color", (64, 64), ("color",)),
]


def main(renders):
    r = ashade.Renderer()
    scene = ashade.Scene.lecture_sphere(64)
    wall = {c[0]: [] for c in CONFIGS}
    inner = {c[0]: [] for c in CONFIGS}
    for k in range(renders + 20):
        for name, size, passes in CONFIGS:
            t0 = time.perf_counter()
            r.render(scene, size=size, passes=passes)
            t = time.perf_counter() - t0
            stages = dict(r.stage_times())
            if k >= 20:  # after the first: pipelines, targets and buffers exist
                wall[name].append(t)
                inner[name].append(stages["frame on the device"] + stages["readback"])
    print(f"{r.device}, {renders} renders each, interleaved; medians\n")
    print("| configuration | Python render() | renderer's frame + readback | ratio |")
    print("|---|---|---|---|")
    base = statistics.median(wall[CONFIGS[0][0]])
    for name, _, _ in CONFIGS:
        w, i = statistics.median(wall[name]), statistics.median(inner[name])
        print(f"| {name} | {w * 1e3:.2f} ms | {i * 1e3:.2f} ms | {w / i:.3f}× |")
    print(f"\ncolour + depth against colour alone (Python wall): "
          f"{statistics.median(wall[CONFIGS[1][0]]) / base:.3f}×")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
