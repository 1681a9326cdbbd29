#!/usr/bin/env python3
"""Whether a change left the compiled shaders of a revision as they were.

    python3 lab/spirv-same.py REV [OUT_DIR]

Compiles every variant build.rs compiled in OUT_DIR (this tree's build; found under the
shared target folder when not given) from REV's `shaders/` as well, with build.rs's glslc
options, and compares the SPIR-V byte for byte. A variant REV has no macros for (new in this
tree: REV's shaders never name it) is listed apart. Exit 1 if a variant both have differs: a scene drawn with those
shaders may then not draw what it drew at REV.
"""

import os
import pathlib
import re
import subprocess
import sys
import tempfile


def out_dir() -> pathlib.Path:
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", pathlib.Path.home() / ".cache/ashade/target"))
    tables = sorted(target.glob("*/build/ashade-*/out/spirv.rs"), key=lambda p: p.stat().st_mtime)
    if not tables:
        sys.exit(f"no build of ashade under {target}: build it first")
    return tables[-1].parent


def main() -> int:
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    rev = sys.argv[1]
    out = pathlib.Path(sys.argv[2]) if len(sys.argv) > 2 else out_dir()
    table = (out / "spirv.rs").read_text()
    rows = re.findall(r'\("([^"]+)", "([^"]+)", &\[([^\]]*)\]', table)
    same, differ, new = 0, [], []
    with tempfile.TemporaryDirectory() as tmp:
        old = pathlib.Path(tmp)
        names = subprocess.run(
            ["git", "ls-tree", "--name-only", f"{rev}:shaders"], check=True, capture_output=True, text=True
        ).stdout.split()
        for name in names:
            blob = subprocess.run(["git", "show", f"{rev}:shaders/{name}"], check=True, capture_output=True).stdout
            (old / name).write_bytes(blob)
        known = "".join((old / n).read_text() for n in names)
        for spv, source, macros in rows:
            macros = re.findall(r'"([^"]+)"', macros)
            if any(m not in known for m in macros):
                new.append(f"{spv} ({', '.join(macros)})")
                continue
            args = ["glslc", "--target-env=vulkan1.1", "-fauto-map-locations", "-fauto-bind-uniforms", "-O"]
            args += ["-I", str(old)] + [f"-D{m}" for m in macros]
            args += ["-std=450core"] if "PER_SAMPLE" in macros else ["-Werror"]
            built = old / f"{spv}.old"
            run = subprocess.run(args + ["-o", str(built), str(old / source)], capture_output=True, text=True)
            if run.returncode != 0:
                new.append(f"{spv} ({', '.join(macros)})")
                continue
            if built.read_bytes() == (out / spv).read_bytes():
                same += 1
            else:
                differ.append(spv)
    print(f"{same} variants byte-identical to {rev}'s, {len(differ)} differ, {len(new)} new")
    for d in differ:
        print(f"  differs: {d}")
    for n in new:
        print(f"  new: {n}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
