"""Issue 13 [Architecture]: the layers import one way only (model <- config <- stats/report <-
engines <- cli, the Python face on top), there is no import circle, and no module is over 600
lines. Read from the source with ``ast`` (nothing is imported), so it also sees imports made
inside functions; imports under ``if TYPE_CHECKING:`` (annotations only) do not count for the
layer order but do for circles (two modules that name each other are one job split in two).
Importing the package face ``jaxtrip`` itself (``from .. import __version__``) counts too: only
its submodules may be imported from below it."""
from __future__ import annotations

import ast
import re
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "jaxtrip"

#: Layer of a module by its path under jaxtrip/ (lower layers never import higher ones).
LAYERS = {"_version": 0, "model": 0, "config": 1, "stats": 2, "report": 2, "io": 2, "provenance": 2, "cache": 2,
          "xla_cpu": 2,
          "engines": 3, "cli": 4, "api": 5, "__init__": 5}


def _modules() -> dict[str, Path]:
    out = {}
    for p in PKG.rglob("*.py"):
        parts = p.relative_to(PKG.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:
        return LAYERS["__init__"]
    return LAYERS[parts[1]]


def _imports(module: str, path: Path, known: set[str], *, typing: bool = False) -> set[str]:
    """The jaxtrip modules ``module`` imports (``typing``: also those under ``if TYPE_CHECKING:``).
    ``from X import a`` imports ``X.a`` when that is a module, and ``X`` (its ``__init__``) for
    any other name; it always runs the ``__init__`` of a subpackage ``X``, so that counts too,
    except for the root package, whose face is imported only for a name taken from it."""
    tree = ast.parse(path.read_text())
    pkg = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    typing_only = set() if typing else {id(n) for node in ast.walk(tree)
                   if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING"
                   for n in ast.walk(node)}                # annotations only: never imported at run time
    found = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - (node.level - 1)]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            subs = [f"{stem}.{a.name}" for a in node.names]
            names = subs if stem == "jaxtrip" and all(s in known for s in subs) else [stem] + subs
        else:
            continue
        for n in names:
            while n and n not in known:
                n = n.rpartition(".")[0]
            if n and n != module:
                found.add(n)
    return found


def test_imports_go_one_way_down_the_layers():
    mods = _modules()
    known = set(mods)
    bad = []
    for m, p in mods.items():
        for dep in _imports(m, p, known):
            if _layer(dep) > _layer(m):
                bad.append(f"{m} (layer {_layer(m)}) imports {dep} (layer {_layer(dep)})")
    assert not bad, "\n".join(sorted(bad))


def test_no_import_circle():
    mods = _modules()
    known = set(mods)
    graph = {m: _imports(m, p, known, typing=True) for m, p in mods.items()}
    # a package's __init__ re-exporting its own submodules is not a circle of two jobs
    for m in graph:
        graph[m] = {d for d in graph[m] if not d.startswith(m + ".")}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                raise AssertionError("import circle: " + " -> ".join(stack[stack.index(d):] + [d]))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_no_module_over_600_lines():
    long = {str(p.relative_to(PKG.parent)): n for p in PKG.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 600}
    assert not long, long


def test_the_model_knows_nothing_above_it():
    mods = _modules()
    known = set(mods)
    for m, p in mods.items():
        if m.startswith("jaxtrip.model"):
            assert all(d.startswith("jaxtrip.model") for d in _imports(m, p, known)), m


#: The engines' table names, which the config layer must not spell (issue 13: "config knows no
#: engine by name: each engine declares its own table", jaxtrip.engines.TABLES).
ENGINE_TABLE_NAMES = re.compile(r"\b(sweep|tune|operability)\b")


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring constants of a module, its classes and functions."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                out.add(id(body[0].value))
    return out


def test_the_config_layer_names_no_engine_table():
    """No string constant under jaxtrip/config (f-string parts included) names an engine's
    table: every table name, shortcut, message and default comes from the
    :class:`~jaxtrip.config.EngineTable` specs a loader is given. Docstrings are not scanned
    (they may cite an engine as an example: behaviour is what must not depend on one);
    comments are not in the ast."""
    bad = []
    for p in sorted((PKG / "config").rglob("*.py")):
        tree = ast.parse(p.read_text())
        docs = _docstrings(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
                m = ENGINE_TABLE_NAMES.search(node.value)
                if m:
                    bad.append(f"{p.relative_to(PKG.parent)}:{node.lineno}: {node.value!r}")
    assert not bad, "\n".join(bad)


def test_every_engine_declares_its_own_table():
    """Each engine package's ``spec`` module holds its table (``TABLE``); jaxtrip.engines.TABLES
    only collects them."""
    from jaxtrip.engines import TABLES
    from jaxtrip.engines.design.spec import TABLE as DESIGN
    from jaxtrip.engines.operability.spec import TABLE as OPERABILITY
    from jaxtrip.engines.sweep.spec import TABLE as SWEEP
    from jaxtrip.engines.trip_plan.spec import TABLE as PLAN
    from jaxtrip.engines.tuning.spec import TABLE as TUNE

    assert TABLES == (SWEEP, TUNE, OPERABILITY, DESIGN, PLAN)
    assert [t.name for t in TABLES] == ["sweep", "tune", "operability", "design", "plan"]


_STATE = """
import sys, jaxtrip.config
def state():
    return {(m, k): repr(v) for m, mod in sorted(sys.modules.items()) if m.startswith("jaxtrip.config")
            for k, v in sorted(vars(mod).items()) if isinstance(v, (list, dict, set, tuple)) and not k.startswith("__")}
before = state()
import jaxtrip.engines.specs, jaxtrip.engines.sweep, jaxtrip.engines.tuning, jaxtrip.engines.operability
import jaxtrip.engines.design, jaxtrip.engines.trip_plan
after = state()
changed = sorted(k for k in before if before[k] != after.get(k))
print(changed or "unchanged")
"""


def test_importing_the_engines_changes_no_config_state():
    """No registry: importing every engine leaves each module-level container of the config
    layer as it was (what a load accepts depends on its ``tables`` argument only, never on
    which modules were imported first). In a fresh interpreter, to see the state before."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(PKG.parent) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    r = subprocess.run([sys.executable, "-c", _STATE], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "unchanged"
