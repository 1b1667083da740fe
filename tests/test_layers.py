"""The layers of the packages (docs/ARCHITECTURE.md): within each, imports only go down; mjx_push imports nothing
of agents, fieldcheck nothing of either; no agents tool imports another; no cycles; and no chain of imports is
longer than MAX_DEPTH modules."""

import ast
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# each package's layers, bottom up; a module's layer is that of its longest matching name ("a.b." matches a.b's
# submodules only, "a.b" the package a.b and its submodules)
LAYERS = {
    "fieldcheck": [["fieldcheck"]],
    "agents": [
        ["agents", "agents.errors"],
        ["agents.config"],
        ["agents.algos"],
        ["agents.replay"],
        ["agents.training"],
        ["agents.host"],
        ["agents.tools"],
        ["agents.train", "agents.__main__"],
    ],
    "mjx_push": [
        ["mjx_push.xla_flags", "mjx_push.gl"],
        ["mjx_push.tasks"],  # the registry (no JAX)
        ["mjx_push.config"],
        ["mjx_push.goals", "mjx_push.types", "mjx_push.interop.registration"],
        ["mjx_push.physics"],
        ["mjx_push.tasks."],  # the tasks themselves
        ["mjx_push.wrappers", "mjx_push.rollout", "mjx_push.render"],
        ["mjx_push"],  # make_env
        ["mjx_push.interop"],
        ["mjx_push.tools"],
        ["mjx_push.sb3", "mjx_push.brax_env", "mjx_push.fidelity"],  # the documented names of interop and tools
    ],
}
MAX_DEPTH = 9


def _modules():
    mods = {}
    for base in LAYERS:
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
    """(package, layer) of a project module; None for train.py and modules of no layer."""
    package = module.split(".")[0]
    best, rank = -1, None
    for i, layer in enumerate(LAYERS.get(package, [])):
        for name in layer:
            match = module.startswith(name) if name.endswith(".") else module == name or module.startswith(name + ".")
            if match and len(name) > best:
                best, rank = len(name), (package, i)
    return rank


def test_imports_only_go_down_the_layers():
    deps = _imports(_modules())
    unranked = [m for m in deps if m != "train" and _rank(m) is None]
    assert not unranked, unranked  # every module has its layer
    up = [
        (m, d)
        for m, ds in deps.items()
        for d in ds
        if m != "train" and _rank(d)[0] == _rank(m)[0] and _rank(d) > _rank(m)
    ]
    assert not up, up
    assert not [(m, d) for m, ds in deps.items() if m.startswith("mjx_push") for d in ds if d.startswith("agents")]
    assert not [(m, d) for m, ds in deps.items() if m.startswith("fieldcheck") for d in ds]  # it imports neither
    tools = [
        (m, d) for m, ds in deps.items() if m.startswith("agents.tools.") for d in ds if d.startswith("agents.tools.")
    ]
    assert not tools, tools  # a tool imports no sibling tool


def test_the_import_graph_has_no_cycle_and_no_long_chain():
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
