#!/usr/bin/env python3
"""Compares two ashade binaries (say, a build of the commit before a change and one after) the
way one process cannot: each round runs the old binary's measurement, then the new one's, so
the machine's drift falls on both alike. Prints the median over the rounds of each figure and
the ratio new / old.

    python3 lab/compare-builds.py OLD NEW [--rounds 7] [--obj A.obj B.obj]

OLD and NEW are `ashade` binaries, each with the `ashade-lab` built beside it (the same
target directory).

Two figures per round:
- frames: `ashade-lab mesh-order OBJ… --frames 31` (1920x1080, flat and Phong, the median
  frame in file order), the steady cost of a frame;
- end to end: the wall time of `ashade render --size 1920x1080 --tessellation 256
  --mode M -o FILE`, process start to exit, for flat and Blinn-Phong.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def frames(binary, objs, out):
    """{(mesh, mode): ms} from one mesh-order run."""
    lab = os.path.join(os.path.dirname(binary), "ashade-lab")
    p = subprocess.run([lab, "mesh-order", *objs, "--frames", "31", "-o", out],
                       capture_output=True, text=True, check=True)
    result = {}
    for line in p.stdout.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 5 and cells[0].endswith(".obj"):
            result[(cells[0], cells[2])] = float(cells[3])
    return result


def end_to_end(binary, mode, out):
    started = time.perf_counter()
    subprocess.run([binary, "render", "--size", "1920x1080", "--tessellation", "256", "--mode", mode,
                    "-o", out], capture_output=True, check=True)
    return (time.perf_counter() - started) * 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--obj", nargs="+", default=[os.path.join(ROOT, "assets/models/spot/spot.obj"),
                                                  os.path.join(ROOT, "assets/models/fandisk.obj")])
    args = ap.parse_args()
    samples = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            print(f"round {r + 1}/{args.rounds}", file=sys.stderr, flush=True)
            for name, binary in (("old", args.old), ("new", args.new)):
                for key, ms in frames(binary, args.obj, os.path.join(tmp, name)).items():
                    samples.setdefault(("frame", *key), {}).setdefault(name, []).append(ms)
                for mode in ("flat", "blinn-phong"):
                    ms = end_to_end(binary, mode, os.path.join(tmp, f"{name}.png"))
                    samples.setdefault(("end to end", "sphere, 256 stacks", mode), {}).setdefault(name, []).append(ms)
    print(f"Median of {args.rounds} rounds, old and new alternating.\n")
    print("| what | scene | mode | old ms | new ms | new / old |")
    print("|---|---|---|---:|---:|---:|")
    for (what, scene, mode), by in samples.items():
        old, new = statistics.median(by["old"]), statistics.median(by["new"])
        print(f"| {what} | {scene} | {mode} | {old:.2f} | {new:.2f} | {new / old:.2f} |")


if __name__ == "__main__":
    main()
