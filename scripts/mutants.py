#!/usr/bin/env python3
"""Mutation check of the test suite: breaks one shading term at a time in the shaders,
rebuilds, runs the GPU suites, and reports which tests caught it. Every file is restored
afterwards, also on Ctrl-C.

    python3 scripts/mutants.py            # all mutations (a few minutes)
    python3 scripts/mutants.py ambient    # those whose name contains 'ambient'
"""
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MUTATIONS = [
    ("drop ambient", "shaders/common.glsl",
     "vec3 c = albedo.rgb * (ambient.rgb + diffuse);",
     "vec3 c = albedo.rgb * diffuse;"),
    ("swap e and l", "shaders/common.glsl",
     "vec3 l = safeNormalize(lightVec[i].xyz - lightVec[i].w * pos, n);",
     "vec3 l = e; e = safeNormalize(lightVec[i].xyz - lightVec[i].w * pos, n);"),
    ("skip renormalisation of the interpolated normal", "shaders/mesh.frag",
     "n = Normal * inversesqrt(len2);",
     "n = Normal;"),
    ("wrong sign in r (phong)", "shaders/common.glsl",
     "vec3 r = -l + 2.0 * nl * n;", "vec3 r = l + 2.0 * nl * n;"),
    ("wrong Gooch blend direction", "shaders/common.glsl",
     "mix(cool, warm, goochT)", "mix(warm, cool, goochT)"),
    ("Blinn half vector e - l", "shaders/common.glsl",
     "vec3 h = safeNormalize(e + l, n);", "vec3 h = safeNormalize(e - l, n);"),
    ("lecture specular strength 1.0", "shaders/common.glsl",
     "lecture += 0.5 * specPow", "lecture += 1.0 * specPow"),
    ("flat lit at the vertex, not the centroid", "shaders/mesh.vert",
     "vecColor = shade(n, faceCentre);", "vecColor = shade(n, world.xyz);"),
    ("silhouette test sign flipped", "shaders/edge.vert",
     "if (facing > 0.0) {", "if (facing < 0.0) {"),
    ("point-lit flat without its centroid variant", "src/render/program.rs",
     '(Interpolation::Face, true, false) => "mesh-face-point.vert.spv",',
     '(Interpolation::Face, true, false) => "mesh-face.vert.spv",'),
    ("Gooch default beta 0.5 (a constant shared by GPU and reference)", "src/scene/mod.rs",
     "            alpha: 0.2,\n            beta: 0.6,", "            alpha: 0.2,\n            beta: 0.5,"),
    ("canonical ambient 0.2 (a constant shared by GPU and reference)", "src/scene/mod.rs",
     "ambient: [0.1; 3],", "ambient: [0.2; 3],"),
]
SUITES = ["--lib", "--test", "conformance", "--test", "modes", "--test", "flat"]


def run(name, path, old, new):
    full = os.path.join(ROOT, path)
    original = open(full).read()
    if old not in original:
        return f"NOT APPLIED (pattern not found in {path})"
    try:
        open(full, "w").write(original.replace(old, new, 1))
        env = dict(os.environ, ASHADE_VALIDATION="1")
        # The same build directory as the Makefile, so nothing is built twice.
        env.setdefault("CARGO_TARGET_DIR", os.path.expanduser("~/.cache/ashade/target"))
        p = subprocess.run(["cargo", "test", "--no-fail-fast", *SUITES, "--", "--test-threads=2"], cwd=ROOT, env=env,
                           capture_output=True, text=True)
        failed = sorted(set(re.findall(r"^test (\S+) \.\.\. FAILED", p.stdout, re.M)))
        if p.returncode != 0 and not failed:
            return "BUILD OR RUN ERROR: " + (p.stderr.strip().splitlines() or ["?"])[-1]
        return ", ".join(failed) if failed else "SURVIVED (no test failed)"
    finally:
        open(full, "w").write(original)


def main():
    pick = sys.argv[1] if len(sys.argv) > 1 else ""
    rows = []
    for m in MUTATIONS:
        if pick in m[0]:
            result = run(*m)
            rows.append((m[0], result))
            print(f"{m[0]}: {result}", flush=True)
    print("\n| mutation | caught by |\n|---|---|")
    for name, result in rows:
        print(f"| {name} | {result} |")
    survived = [r for r in rows if not r[1] or r[1].startswith(("SURVIVED", "NOT APPLIED", "BUILD"))]
    sys.exit(1 if survived else 0)


if __name__ == "__main__":
    main()
