#!/usr/bin/env python3
"""Mutation check of the test suite and of `ashade conform`: breaks one thing at a time (a
shading term, a shared constant, a piece of geometry, the viewport), rebuilds, runs the
suites and conform, and reports which tests and how many conform cases caught it. Every file
is restored afterwards, also on Ctrl-C. The table of a full run is written to
docs/testing/mutants.md, with the commit it ran on; that file is the committed run. Exit 1
when any mutation survives.

    python3 scripts/mutants.py            # all mutations (about 45 minutes on 2 cores)
    python3 scripts/mutants.py ambient    # those whose name contains 'ambient' (no table)
"""
import datetime
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# (name, [(file, text, replacement), ...]): every edit of a mutation is applied together.
MUTATIONS = [
    ("drop ambient", [("shaders/common.glsl",
     "vec3 c = cr * (ambient.rgb + diffuse);",
     "vec3 c = cr * diffuse;")]),
    ("swap e and l", [("shaders/common.glsl",
     "vec3 l = safeNormalize(toLight, n);",
     "vec3 l = e; e = safeNormalize(toLight, n);")]),
    ("skip renormalisation of the interpolated normal", [("shaders/mesh.frag",
     "n = Normal * inversesqrt(len2);",
     "n = Normal;")]),
    ("wrong sign in r (phong)", [("shaders/common.glsl",
     "vec3 r = -l + 2.0 * nl * n;", "vec3 r = l + 2.0 * nl * n;")]),
    ("wrong Gooch blend direction", [("shaders/common.glsl",
     "mix(cool, warm, goochT)", "mix(warm, cool, goochT)")]),
    ("Blinn half vector e - l", [("shaders/common.glsl",
     "vec3 h = safeNormalize(e + l, n);", "vec3 h = safeNormalize(e - l, n);")]),
    ("lecture specular strength 1.0", [("shaders/common.glsl",
     "lecture += 0.5 * specPow", "lecture += 1.0 * specPow")]),
    ("flat lit at the vertex, not the centroid", [("shaders/mesh.vert",
     "vecColor = shade(n, faceCentre, tint);", "vecColor = shade(n, world.xyz, tint);")]),
    ("silhouette test sign flipped", [("shaders/edge.vert",
     "if (facing > 0.0) {", "if (facing < 0.0) {")]),
    ("point-lit flat without its centroid variant", [("src/render/program.rs",
     '(Interpolation::Face, true, false) => "mesh-face-point.vert.spv",',
     '(Interpolation::Face, true, false) => "mesh-face.vert.spv",')]),
    ("Gooch default beta 0.5 (a constant shared by GPU and reference)", [("src/scene/mod.rs",
     "            alpha: 0.2,\n            beta: 0.6,", "            alpha: 0.2,\n            beta: 0.5,")]),
    ("canonical ambient 0.2 (a constant shared by GPU and reference)", [("src/scene/mod.rs",
     "ambient: [0.1; 3],", "ambient: [0.2; 3],")]),
    # Subtle ones: a near-miss of each term rather than a dropped one.
    ("Phong exponent p scaled by 1.25", [("shaders/common.glsl",
     "float p = specular.w;", "float p = 1.25 * specular.w;")]),
    ("face centroid (a + a + c)/3 (shared mesh code)", [("src/mesh/mod.rs",
     "let [a, b, c] = self.triangle(t).map(|i| self.position(i));\n        (a + b + c) / 3.0",
     "let [a, b, c] = self.triangle(t).map(|i| self.position(i));\n        (a + a + c) / 3.0")]),
    ("Blinn half vector not normalised", [("shaders/common.glsl",
     "vec3 h = safeNormalize(e + l, n);", "vec3 h = e + l;")]),
    ("lecture ambient added after the texture", [
        ("shaders/common.glsl",
         "lecture += 0.1 * cl + max(nl, 0.0) * cl;", "lecture += max(nl, 0.0) * cl;"),
        ("shaders/mesh.frag",
         "c *= texel.rgb;",
         "c = c * texel.rgb + (MODEL == MODEL_LECTURE ? 0.1 * lightColor[0].rgb : vec3(0.0));"),
    ]),
    ("Gooch t from n.e instead of n.l", [("shaders/common.glsl",
     "goochT = (1.0 + nl) * 0.5;", "goochT = (1.0 + dot(n, e)) * 0.5;")]),
    ("flat provoking vertex carries the next triangle's face values", [("src/render/pack.rs",
     "let face = list.faces.get(v).and_then(",
     "let face = list.faces.get(v + 1).and_then(")]),
    ("flat list wound backwards (every triangle)", [("src/render/pack.rs",
     ".flat_map(|&t| mesh.triangle(t as usize).map(|i| i as u32))",
     ".flat_map(|&t| { let [a, b, c] = mesh.triangle(t as usize); [a as u32, c as u32, b as u32] })")]),
    # Defects of a few percent in one term, each below the per-pixel tolerance: the bias
    # bound of `ashade conform` is what must catch them.
    ("ambient 10 % high", [("shaders/common.glsl",
     "vec3 c = cr * (ambient.rgb + diffuse);",
     "vec3 c = cr * (1.1 * ambient.rgb + diffuse);")]),
    ("diffuse 1.5 % high", [("shaders/common.glsl",
     "diffuse += cl * max(nl, 0.0);", "diffuse += 1.015 * cl * max(nl, 0.0);")]),
    ("Phong exponent 3 % high", [("shaders/common.glsl",
     "float p = specular.w;", "float p = 1.03 * specular.w;")]),
    ("highlight colour 1.5 % low", [
        ("shaders/common.glsl",
         "return mix(cool, warm, goochT) + cs * highlight;",
         "return mix(cool, warm, goochT) + 0.985 * cs * highlight;"),
        ("shaders/common.glsl",
         "c += cs * highlight;", "c += 0.985 * cs * highlight;"),
    ]),
    ("Gooch blend 2 % toward warm", [("shaders/common.glsl",
     "goochT = (1.0 + nl) * 0.5;", "goochT = min((1.0 + nl) * 0.51, 1.0);")]),
    ("lecture ambient 0.11 instead of 0.1", [("shaders/common.glsl",
     "lecture += 0.1 * cl + max(nl, 0.0) * cl;", "lecture += 0.11 * cl + max(nl, 0.0) * cl;")]),
    ("lecture specular strength 0.49 instead of 0.5", [("shaders/common.glsl",
     "lecture += 0.5 * specPow", "lecture += 0.49 * specPow")]),
    # Conservative rules made looser: each has a test on both sides of its boundary.
    ("culling's reach without the near rectangle's half-extents", [("src/render/cull.rs",
     "let reach = (camera.near.powi(2) + hw * hw + hh * hh).sqrt() * 1.01",
     "let reach = (camera.near.powi(2) + 0.0 * (hw * hw + hh * hh)).sqrt() * 1.01")]),
    ("the budget's reach of the faces, not the corners", [("src/budget/levels.rs",
     ".map(|i| (mesh.position(i) - middle).length())",
     ".map(|i| (mesh.position(i) - middle).abs().max_element())")]),
    ("the budget's eye inside at half the reach", [("src/budget/levels.rs",
     "if distance <= radius {", "if distance <= 0.5 * radius {")]),
    ("framing's far plane at 0.85 of the radius", [("src/scene/camera.rs",
     "far: distance + radius * 1.5,", "far: distance + radius * 0.85,")]),
    ("framing's near plane at 0.85 of the radius", [("src/scene/camera.rs",
     "near: (distance - radius * 1.5)", "near: (distance - radius * 0.85)")]),
    ("viewport shifted one pixel right", [("src/vk/commands.rs",
     "        let viewport = vk::Viewport {\n            x: 0.0,",
     "        let viewport = vk::Viewport {\n            x: 1.0,")]),
]
SUITES = ["--lib", "--test", "conformance", "--test", "modes", "--test", "flat", "--test", "extremes",
          "--test", "outputs", "--test", "culling", "--test", "budget", "--test", "scenes", "--test", "golden"]
TABLE = os.path.join(ROOT, "docs", "testing", "mutants.md")


def conform(env):
    """`ashade conform` of the mutated build: which cases fail, and how many of them have no
    pixel beyond the per-pixel tolerance (caught by the bias bound or FLIP alone)."""
    exe = os.path.join(env["CARGO_TARGET_DIR"], "debug", "ashade")
    out = os.path.join(env["CARGO_TARGET_DIR"], "mutants-conform")
    p = subprocess.run([exe, "conform", "--out", out], cwd=ROOT, env=env, capture_output=True, text=True)
    failed = [l for l in p.stdout.splitlines() if " ... Fail (" in l]
    if p.returncode not in (0, 3) or (p.returncode == 3) != bool(failed):
        return "RUN ERROR: " + (p.stderr.strip().splitlines() or ["?"])[-1]
    if not failed:
        return "SURVIVED (every case passes)"
    below = sum(" 0 px beyond" in l for l in failed)
    return f"{len(failed)} cases fail, {below} of them with no pixel beyond the per-pixel tolerance"


def run(name, edits):
    """(conform's result, the tests that failed) with `edits` applied."""
    originals = {}
    try:
        for path, old, new in edits:
            full = os.path.join(ROOT, path)
            text = originals.get(full) or open(full).read()
            originals.setdefault(full, text)
            current = open(full).read()
            if old not in current:
                return "", f"NOT APPLIED (pattern not found in {path})"
            open(full, "w").write(current.replace(old, new, 1))
        env = dict(os.environ, ASHADE_VALIDATION="1")
        # The same build directory as the Makefile, so nothing is built twice.
        env.setdefault("CARGO_TARGET_DIR", os.path.expanduser("~/.cache/ashade/target"))
        p = subprocess.run(["cargo", "test", "--no-fail-fast", *SUITES, "--", "--test-threads=2"], cwd=ROOT, env=env,
                           capture_output=True, text=True)
        failed = sorted(set(re.findall(r"^test (\S+) \.\.\. FAILED", p.stdout, re.M)))
        if p.returncode != 0 and not failed:
            return "", "BUILD OR RUN ERROR: " + (p.stderr.strip().splitlines() or ["?"])[-1]
        # `cargo test` built the binary with the mutation.
        return conform(env), ", ".join(failed) if failed else "SURVIVED (no test failed)"
    finally:
        for full, text in originals.items():
            open(full, "w").write(text)


def shader_side(edits):
    return any(path.startswith("shaders/") for path, _, _ in edits)


def main():
    pick = sys.argv[1] if len(sys.argv) > 1 else ""
    rows = []
    for name, edits in MUTATIONS:
        if pick in name:
            by_conform, by_tests = run(name, edits)
            # A shader-side defect must be caught by `ashade conform`, the rest by the tests.
            needed = by_conform if shader_side(edits) else by_tests
            caught = bool(needed) and not needed.startswith(("SURVIVED", "NOT APPLIED", "BUILD", "RUN ERROR"))
            rows.append((name, "shaders" if shader_side(edits) else "host", by_conform, by_tests, caught))
            print(f"{name}: conform: {by_conform or '-'}; tests: {by_tests}", flush=True)
    table = "| mutation | side | `ashade conform` | tests that fail |\n|---|---|---|---|\n" + "".join(
        f"| {n} | {side} | {c or '-'} | {t} |\n" for n, side, c, t, _ in rows)
    print("\n" + table)
    survived = [r for r in rows if not r[4]]
    if not pick:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True).stdout.strip()
        os.makedirs(os.path.dirname(TABLE), exist_ok=True)
        with open(TABLE, "w") as f:
            f.write("# Mutation run\n\n")
            f.write(f"Written by `make mutants` (scripts/mutants.py) on {datetime.date.today()}, at commit "
                    f"{commit}{' with local changes' if dirty else ''}. Each row is one mutation, applied alone, "
                    f"then `cargo test {' '.join(SUITES)}` and `ashade conform` (every case) of that build. "
                    "A mutation of the shaders counts as caught when `ashade conform` fails a case, one of "
                    "the host code when a test fails. ")
            f.write(f"{len(rows) - len(survived)} of {len(rows)} caught.\n\n")
            f.write(table)
        print(f"wrote {os.path.relpath(TABLE, ROOT)}")
    sys.exit(1 if survived else 0)


if __name__ == "__main__":
    main()
