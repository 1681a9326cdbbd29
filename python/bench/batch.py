"""Items per second for 200 small assets: a shell loop over `ashade render`, `ashade batch`,
and the Ray driver with 1 and 2 actors; prints a Markdown table.

The assets: the models in assets/ (OBJ and glTF) and generated TOML variants (spheres and
tori of 8 to 64 stacks under 4 modes), each a 128 x 128 thumbnail of one view.

    python python/bench/batch.py [ASHADE_BIN]
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import ashade

ROOT = Path(__file__).resolve().parents[2]
BIN = sys.argv[1] if len(sys.argv) > 1 else str(Path.home() / ".cache/ashade/target/debug/ashade")
MODES = ["flat", "gouraud", "phong", "gooch"]


def make_items(folder):
    models = ["teapot.obj", "fandisk.obj", "spot/spot.obj", "spot/spot.glb"]
    items = []
    for m in models:
        src = ROOT / "assets/models" / m
        for k, mode in enumerate(MODES):
            items.append((str(src), mode, f"{Path(m).stem}-{Path(m).suffix[1:]}-{mode}"))
    n = 0
    while len(items) < 200:
        mesh, stacks, mode = ["sphere", "torus"][n % 2], 8 + n % 57, MODES[n % 4]
        toml = folder / f"gen{n}.toml"
        toml.write_text(
            '[output]\nsize = [128, 128]\n[camera]\neye = [0.0, 0.6, 3.2]\ntarget = [0.0, 0.0, 0.0]\n'
            f'[[object]]\nmesh = "{mesh}"\nstacks = {stacks}\n'
        )
        items.append((str(toml), mode, f"gen{n}"))
        n += 1
    return items


def main():
    work = Path(tempfile.mkdtemp(prefix="ashade-batch-bench-"))
    items = make_items(work)
    manifest = work / "m.jsonl"
    lines = ['{"defaults": {"size": [128, 128], "output": "{name}.png"}}']
    lines += [f'{{"asset": "{a}", "name": "{name}", "modes": ["{mode}"]}}' for a, mode, name in items]
    manifest.write_text("\n".join(lines) + "\n")
    results = {}

    t = time.perf_counter()
    for a, mode, name in items:
        out = work / "loop" / f"{name}.png"
        out.parent.mkdir(exist_ok=True)
        subprocess.run([BIN, "render", a, "--size", "128x128", "--mode", mode, "-o", str(out)],
                       check=True, capture_output=True)
    results["shell loop over `ashade render`"] = time.perf_counter() - t

    t = time.perf_counter()
    subprocess.run([BIN, "batch", str(manifest), "--out", str(work / "batch"), "-q"], check=True, capture_output=True)
    results["`ashade batch`"] = time.perf_counter() - t

    import ray
    import ashade.ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    for actors in (1, 2):
        t = time.perf_counter()
        ashade.ray.run(manifest, out=work / f"ray{actors}", actors=actors, chunk=10)
        results[f"Ray driver, {actors} actor{'s' * (actors > 1)}"] = time.perf_counter() - t
    ray.shutdown()

    print(f"{len(items)} items, 128 x 128, one view each; {os.cpu_count()} cores\n")
    print("| run | wall | items/s |")
    print("|---|---|---|")
    for k, v in results.items():
        print(f"| {k} | {v:.1f} s | {len(items) / v:.1f} |")
    loop, batch = results["shell loop over `ashade render`"], results["`ashade batch`"]
    print(f"\nper-item overhead saved by one shared renderer: {(loop - batch) / len(items) * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
