#!/usr/bin/env python3
"""Mutation check of the test suite and of `ashade conform`: breaks one thing at a time (a
shading term, a shared constant, a piece of geometry, the viewport), rebuilds, runs the
suites and conform, and reports which tests and how many conform cases caught it. Every file
is restored afterwards, also on Ctrl-C. The table of a full run is written to
docs/testing/mutants.md, with the commit it ran on; that file is the committed run. Exit 1
when any mutation survives.

    python3 scripts/mutants.py            # all mutations (about 90 minutes on 2 cores)
    python3 scripts/mutants.py --doors    # the doors' rules alone (about 45 minutes)
    python3 scripts/mutants.py --shading  # the shading, culling, budget and framing rows alone
    python3 scripts/mutants.py ambient    # those whose name contains 'ambient' (no table)

A full run rewrites both of the table's sections, `--doors` and `--shading` their own.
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
     "shading.interpolation == Interpolation::Face && (point_lights || shading.model != Model::Lambert)",
     "shading.interpolation == Interpolation::Face && shading.model != Model::Lambert")]),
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

# The doors' rules (docs/gltf.md, docs/batch.md, docs/passes.md, the intrinsics convention,
# Python's conversions and exceptions), each broken in the smallest plausible way. Each row
# names the group it breaks and the suite that should catch it (SUITE_SETS below, or its own
# commands after its edits); none of
# them needs `ashade conform`, whose cases do not go through these doors' rules.
DOORS = [
    ("gltf materials", "p from alpha = roughness, not roughness squared", [("src/import/gltf/material.rs",
     "let alpha = (roughness.clamp(0.0, 1.0) * roughness.clamp(0.0, 1.0)).max(1e-4);",
     "let alpha = roughness.clamp(0.0, 1.0).max(1e-4);")]),
    ("gltf materials", "F0 mixed toward the base colour by 1 - metallic", [("src/import/gltf/material.rs",
     "specular: base.map(|c| 0.04 + (c - 0.04) * metallic),",
     "specular: base.map(|c| 0.04 + (c - 0.04) * (1.0 - metallic)),")]),
    ("gltf textures", "KHR_texture_transform rotated the other way", [("src/import/gltf/material.rs",
     "let matrix = [[cos * sx, sin * sy, ox], [-sin * sx, cos * sy, oy]];",
     "let matrix = [[cos * sx, -sin * sy, ox], [sin * sx, cos * sy, oy]];")]),
    ("gltf samplers", "MIRRORED_REPEAT read as REPEAT", [("src/import/gltf/material.rs",
     "WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,",
     "WrappingMode::MirroredRepeat => Wrap::Repeat,")]),
    ("gltf lights", "c_l without the intensity", [("src/import/gltf/mod.rs",
     "let color = l.color().map(|c| c * l.intensity());",
     "let color = l.color();")]),
    ("gltf lights", "spot inner cone read as its full angle", [("src/import/gltf/mod.rs",
     "inner_deg: (inner_cone_angle as f64).to_degrees(),",
     "inner_deg: (inner_cone_angle as f64).to_degrees() * 0.5,")]),
    ("gltf lights", "the range window (d/range)^2, not ^4 (the reference's falloff)", [("src/scene/mod.rs",
     "let window = range.map_or(1.0, |r| (1.0 - (d2 / (r * r)).powi(2)).clamp(0.0, 1.0));",
     "let window = range.map_or(1.0, |r| (1.0 - d2 / (r * r)).clamp(0.0, 1.0));")],
     [["cargo", "test", "--no-fail-fast", "--lib", "scene::"]]),
    ("gltf cameras", "yfov read as the half-angle", [("src/import/gltf/mod.rs",
     "fov_y_deg: fov_y.to_degrees(),", "fov_y_deg: (2.0 * fov_y).to_degrees(),")]),
    ("gltf cameras", "an absent zfar at 1000, not infinite", [("src/import/gltf/mod.rs",
     "far: far.map_or(f64::INFINITY, |f| f as f64),", "far: far.map_or(1000.0, |f| f as f64),")]),
    ("gltf animation", "STEP takes the next key", [("src/scene/animation.rs",
     "I::Step => value(k),", "I::Step => value(k + 1),")]),
    ("gltf animation", "CUBICSPLINE tangents not scaled by the key interval", [("src/scene/animation.rs",
     "let (p0, m0) = (value(k), self.values[3 * k + 2] * dt);\n                let (p1, m1) = (value(k + 1), self.values[3 * (k + 1)] * dt);",
     "let (p0, m0) = (value(k), self.values[3 * k + 2]);\n                let (p1, m1) = (value(k + 1), self.values[3 * (k + 1)]);")]),
    ("gltf node transforms", "a child's transform applied before its parent's", [("src/import/gltf/mod.rs",
     "let world = parent * animation::local_of(&node).matrix();",
     "let world = animation::local_of(&node).matrix() * parent;")]),
    ("gltf node transforms", "a node's children read last to first", [("src/import/gltf/mod.rs",
     "stack.extend(children.into_iter().rev().map(", "stack.extend(children.into_iter().map(")]),
    ("gltf materials", "the emissive colour not added per pixel", [("shaders/mesh.frag",
     "    c += emissive.rgb;", "    c += vec3(0.0);")]),
    ("gltf accessors", "an accessor without a bufferView refused as missing data", [("src/import/gltf/mod.rs",
     'if first.is_none() && !at.starts_with("extensionsRequired") && !zeros {',
     'if first.is_none() && !at.starts_with("extensionsRequired") && (zeros || !zeros) {')]),
    ("batch defaults", "the manifest's defaults line over the command's flags", [("src/batch.rs",
     ".or(&given.clone().or(&defaults));", ".or(&defaults.clone().or(&given));")]),
    ("batch names", "an item named by its file name, extension and all", [("src/batch.rs",
     ".file_stem()", ".file_name()")]),
    ("batch rerun", "a rerun skips an ok item whose files are gone", [("src/batch.rs",
     'self.status == "ok" && self.outputs.iter().all(|o| out.join(o).is_file())',
     'self.status == "ok"')]),
    ("batch shards", "shard i takes the items k with k + 1 = i mod n", [("src/batch.rs",
     ".filter(|it| it.index as u32 % options.shard.count == options.shard.index)",
     ".filter(|it| (it.index as u32 + 1) % options.shard.count == options.shard.index)")]),
    ("batch merge", "merge accepts an item recorded twice", [("src/batch.rs",
     "if !missing.is_empty() || !twice.is_empty() {", "if !missing.is_empty() {")]),
    ("batch exit codes", "a batch with failed items exits 0", [("cli/src/cli/batch.rs",
     "Ok(if failed > 0 { ITEM_FAILED } else { 0 })", "Ok(0)")]),
    ("passes", "the id pass's background 0, not 2^32 - 1", [("src/render/target.rs",
     "(&self.id, uint(u32::MAX)),", "(&self.id, uint(0)),")]),
    ("passes", "the depth pass's background 0, not +inf", [("src/scene/camera.rs",
     "        if z <= 0.0 {\n            return f64::INFINITY;", "        if z <= 0.0 {\n            return 0.0;")]),
    ("passes", "depth-ray as depth times the cosine", [("src/frame.rs",
     "*d = (*d as f64 / camera.ray_direction(x, y, w, h).dot(forward)) as f32;",
     "*d = (*d as f64 * camera.ray_direction(x, y, w, h).dot(forward)) as f32;")]),
    ("intrinsics", "cy measured from the bottom row", [("src/scene/camera.rs",
     "intrinsics: Some([fx / w, fy / h, cx / w, cy / h]),", "intrinsics: Some([fx / w, fy / h, cx / w, 1.0 - cy / h]),")]),
    ("python conversions", "Python's colour from channels 1..4 (G, B, A)", [("python/src/lib.rs",
     "PySlice::new(py, 0, 3, 1)", "PySlice::new(py, 1, 4, 1)")]),
    ("python exceptions", "bad input raised as DeviceError", [("python/src/lib.rs",
     "e if e.is_input() => InvalidInput::new_err(message),", "e if e.is_input() => DeviceError::new_err(message),")]),
]
SUITES = ["--lib", "--test", "conformance", "--test", "modes", "--test", "flat", "--test", "extremes",
          "--test", "outputs", "--test", "culling", "--test", "budget", "--test", "scenes", "--test", "golden"]
# The suites a door's row runs, by the first word of its group.
CLI = ["cargo", "test", "--no-fail-fast", "-p", "ashade-cli"]
SUITE_SETS = {
    "gltf": [CLI + ["--test", "gltf"]],
    "batch": [CLI + ["--test", "batch"]],
    "passes": [CLI + ["--test", "outputs"]],
    "intrinsics": [CLI + ["--test", "outputs"], ["cargo", "build", "-p", "ashade-cli"],
                   ["bash", "scripts/python-test.sh"]],
    # The binding's tests compare with the binary: it is built with the mutation first.
    "python": [["cargo", "build", "-p", "ashade-cli"], ["bash", "scripts/python-test.sh"]],
}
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


def failed_tests(p):
    """The tests a finished `cargo test` or pytest run reports failed."""
    out = p.stdout + p.stderr
    rust = re.findall(r"^test (\S+) \.\.\. FAILED", out, re.M)
    python = re.findall(r"^FAILED \S+::(\w+)", out, re.M)
    return sorted(set(rust + python))


def run(name, edits, suites=None):
    """(conform's result, the tests that failed) with `edits` applied; `suites`: the commands
    of a door's row (else the shading suites and `ashade conform`)."""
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
        commands = suites or [["cargo", "test", "--no-fail-fast", *SUITES, "--", "--test-threads=2"]]
        failed = []
        for command in commands:
            p = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
            found = failed_tests(p)
            if p.returncode != 0 and not found:
                return "", "BUILD OR RUN ERROR: " + (p.stderr.strip().splitlines() or ["?"])[-1]
            failed += found
        # `cargo test` built the binary with the mutation.
        by_conform = "" if suites else conform(env)
        return by_conform, ", ".join(failed) if failed else "SURVIVED (no test failed)"
    finally:
        for full, text in originals.items():
            open(full, "w").write(text)


def shader_side(edits):
    return any(path.startswith("shaders/") for path, _, _ in edits)


def caught(result):
    return bool(result) and not result.startswith(("SURVIVED", "NOT APPLIED", "BUILD", "RUN ERROR"))


def section(title, intro, header, rows):
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":!docs"],
                           cwd=ROOT, capture_output=True, text=True).stdout.strip()
    n = sum(r[-1] for r in rows)
    return (f"## {title}\n\nWritten by `make mutants` (scripts/mutants.py) on {datetime.date.today()}, at commit "
            f"{commit}{' with local changes' if dirty else ''}. {intro} {n} of {len(rows)} caught.\n\n"
            + header + "".join("| " + " | ".join(r[:-1]) + " |\n" for r in rows))


def write_sections(new):
    """Replaces the sections of the table that this run wrote, keeping the others."""
    old = open(TABLE).read() if os.path.exists(TABLE) else ""
    kept = {}
    for part in old.split("\n## ")[1:]:
        kept[part.split("\n", 1)[0]] = "## " + part.rstrip("\n") + "\n"
    kept.update(new)
    order = ["Shading, culling, budget, framing", "The doors"]
    os.makedirs(os.path.dirname(TABLE), exist_ok=True)
    with open(TABLE, "w") as f:
        f.write("# Mutation runs\n\n" + "\n".join(kept[k] for k in order if k in kept))
    print(f"wrote {os.path.relpath(TABLE, ROOT)}")


def main():
    args = sys.argv[1:]
    doors_only, shading_only = "--doors" in args, "--shading" in args
    pick = next((a for a in args if not a.startswith("--")), "")
    rows, door_rows = [], []
    for name, edits in ([] if doors_only else MUTATIONS):
        if pick in name:
            by_conform, by_tests = run(name, edits)
            # A shader-side defect must be caught by `ashade conform`, the rest by the tests.
            side = "shaders" if shader_side(edits) else "host"
            ok = caught(by_conform if side == "shaders" else by_tests)
            rows.append((name, side, by_conform or "-", by_tests, ok))
            print(f"{name}: conform: {by_conform or '-'}; tests: {by_tests}", flush=True)
    for group, name, edits, *own in ([] if shading_only else DOORS):
        if pick in name or pick in group:
            _, by_tests = run(name, edits, own[0] if own else SUITE_SETS[group.split()[0]])
            door_rows.append((group, name, by_tests, caught(by_tests)))
            print(f"{group}: {name}: tests: {by_tests}", flush=True)
    new = {}
    if rows:
        new["Shading, culling, budget, framing"] = section(
            "Shading, culling, budget, framing",
            f"Each row is one mutation, applied alone, then `cargo test {' '.join(SUITES)}` and `ashade conform` "
            "(every case) of that build. A mutation of the shaders counts as caught when `ashade conform` fails "
            "a case, one of the host code when a test fails.",
            "| mutation | side | `ashade conform` | tests that fail |\n|---|---|---|---|\n", rows)
    if door_rows:
        new["The doors"] = section(
            "The doors",
            "Each row breaks one rule that docs/gltf.md, docs/batch.md or docs/passes.md states, the intrinsics "
            "convention or the Python binding's, applied alone, then the suite of its group (glTF: `cargo test -p "
            "ashade-cli --test gltf`; batch: `--test batch`; passes and intrinsics: `--test outputs`; Python: the "
            "binary rebuilt, then `bash scripts/python-test.sh`). It counts as caught when a test fails.",
            "| group | mutation | tests that fail |\n|---|---|---|\n", door_rows)
    for r in rows + door_rows:
        print(" | ".join(str(x) for x in r))
    survived = [r for r in rows + door_rows if not r[-1]]
    if not pick and new:
        write_sections(new)
    sys.exit(1 if survived else 0)


if __name__ == "__main__":
    main()
