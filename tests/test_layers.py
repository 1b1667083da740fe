"""The package layers of agents/ (docs/ARCHITECTURE.md): imports only go down, no cycles, and no
chain of imports is longer than 9 modules."""

import ast
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ORDER = ["agents.errors", "agents.config", "agents.algos", "agents.replay", "agents.host", "agents.tools"]
MAX_DEPTH = 9


def _modules():
    mods = {}
    for base in ("agents", "mjx_push"):
        for dirpath, _, files in os.walk(os.path.join(ROOT, base)):
            for f in files:
                if f.endswith(".py"):
                    rel = os.path.relpath(os.path.join(dirpath, f), ROOT)[:-3].replace(os.sep, ".")
                    mods[rel[:-9] if rel.endswith(".__init__") else rel] = os.path.join(dirpath, f)
    mods["train"] = os.path.join(ROOT, "train.py")
    return mods


def _imports(mods):
    """{module: the project modules it imports} (``from a.b import c`` names a.b.c when that is a module)."""
    deps = {}
    for name, path in mods.items():
        found = set()
        for node in ast.walk(ast.parse(open(path).read())):
            if isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module:
                subs = {f"{node.module}.{a.name}" for a in node.names} & set(mods)
                found |= subs or {node.module}
                if len(subs) < len(node.names):
                    found.add(node.module)
        out = set()
        for m in found:
            while m and m not in mods:
                m = m.rsplit(".", 1)[0] if "." in m else ""
            if m and m != name:
                out.add(m)
        deps[name] = out
    return deps


def _rank(module: str):
    """The layer of an agents module (entry modules agents/<tool>.py above the tools), None elsewhere."""
    for i, prefix in enumerate(ORDER):
        if module == prefix or module.startswith(prefix + "."):
            return i
    return len(ORDER) if module.startswith("agents.") else None


def test_imports_only_go_down_the_layers():
    deps = _imports(_modules())
    up = [
        (m, d)
        for m, ds in deps.items()
        for d in ds
        if _rank(m) is not None and _rank(d) is not None and _rank(d) > _rank(m)
    ]
    assert not up, up
    assert not [(m, d) for m, ds in deps.items() if m.startswith("mjx_push") for d in ds if d.startswith("agents")]
    tools = [
        (m, d) for m, ds in deps.items() if m.startswith("agents.tools.") for d in ds if d.startswith("agents.tools.")
    ]
    assert not tools, tools  # a tool imports no sibling tool


def test_the_import_graph_has_no_cycle_and_is_at_most_nine_deep():
    deps = _imports(_modules())
    depth, active = {}, []

    def layer(m):
        if m in depth:
            return depth[m]
        assert m not in active, f"import cycle: {' -> '.join(active[active.index(m) :] + [m])}"
        active.append(m)
        depth[m] = 1 + max((layer(d) for d in deps[m]), default=0)
        active.pop()
        return depth[m]

    deepest = max(deps, key=layer)
    assert depth[deepest] <= MAX_DEPTH, (deepest, depth[deepest])
