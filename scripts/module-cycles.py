#!/usr/bin/env python3
"""Fails when a module of src/ imports one that imports it back, or when the top-level
modules import each other in a cycle of any length (`make lint` runs it).

A module's imports are the `crate::`, `super::` and `self::` paths in its code outside
comments and its test module; a name the crate root re-exports counts as an import of the
module it comes from. Parent modules naming their own children (`mod x; pub use x::...`)
are not imports in this sense."""

import glob
import re
import sys


def module_of(path):
    parts = path[len("src/"):-len(".rs")].split("/")
    return tuple(parts[:-1] if parts[-1] in ("mod", "lib", "main") else parts)


files = {module_of(f): f for f in glob.glob("src/**/*.rs", recursive=True)}
# (module, name) -> the child module a `pub use child::...` of that module takes it from.
reexported = {}
for module, path in files.items():
    text = open(path).read()
    for child, names in re.findall(r"pub(?:\(crate\))? use (\w+)::\{([^}]*)\}", text):
        for name in names.split(","):
            reexported[(module, name.strip())] = module + (child,)
    for child, name in re.findall(r"pub(?:\(crate\))? use (\w+)::(\w+);", text):
        reexported[(module, name)] = module + (child,)


def target(current, path):
    """The module a path names (the longest prefix that is a module), or None."""
    parts = path.split("::")
    if parts[0] == "crate":
        base, parts = [], parts[1:]
    elif parts[0] == "super":
        base, parts = list(current[:-1]), parts[1:]
        while parts and parts[0] == "super":
            base, parts = base[:-1], parts[1:]
    elif parts[0] == "self":
        base, parts = list(current), parts[1:]
    else:
        return None
    found, used = None, 0
    while tuple(base + parts[:used]) in files:
        found = tuple(base + parts[:used])
        if used == len(parts):
            break
        used += 1
    i = used - 1 if found is not None and found != tuple(base + parts[:used]) else used
    # A name the module found re-exports from a child is an import of that child.
    while found is not None and i < len(parts) and (found, parts[i]) in reexported:
        found = reexported[(found, parts[i])]
        if found not in files:
            return None
        i += 1
    return found


edges = set()
for module, path in files.items():
    code = open(path).read().split("#[cfg(test)]")[0]
    code = re.sub(r"//[^\n]*", "", code)
    paths = re.findall(r"\b((?:crate|super|self)(?:::\w+)+)", code)
    for prefix, group in re.findall(r"\b(crate|super|self)::\{([^}]*)\}", code):
        paths += [f"{prefix}::{item.strip()}" for item in group.split(",") if item.strip()]
    for p in paths:
        t = target(module, p)
        if t is not None and t != module:
            edges.add((module, t))

failures = [f"{'::'.join(a)} <-> {'::'.join(b)}" for a, b in sorted(edges) if (b, a) in edges and a < b]

# Cycles of any length among the top-level modules (Tarjan's strongly connected components).
graph = {}
for a, b in edges:
    if a and b and a[0] != b[0]:
        graph.setdefault(a[0], set()).add(b[0])
index, low, stack, on_stack, counter = {}, {}, [], set(), [0]


def visit(v):
    index[v] = low[v] = counter[0]
    counter[0] += 1
    stack.append(v)
    on_stack.add(v)
    for w in graph.get(v, ()):
        if w not in index:
            visit(w)
            low[v] = min(low[v], low[w])
        elif w in on_stack:
            low[v] = min(low[v], index[w])
    if low[v] == index[v]:
        component = []
        while True:
            w = stack.pop()
            on_stack.discard(w)
            component.append(w)
            if w == v:
                break
        if len(component) > 1:
            failures.append("cycle: " + " -> ".join(sorted(component)))


for v in list(graph):
    if v not in index:
        visit(v)

if failures:
    print("modules importing each other:\n  " + "\n  ".join(failures), file=sys.stderr)
    sys.exit(1)
print(f"module imports: {len(edges)} between {len(files)} modules, none mutual, no top-level cycle")
