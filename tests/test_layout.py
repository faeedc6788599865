"""The house rules of the source tree, checked on the files themselves (with ``ast``).

* no import circles among the modules of ``gearmj`` (``gearmj.analytic`` and
  ``gearmj.reports`` included), counting imports inside functions and ``TYPE_CHECKING``;
* a layer never imports one above it (the order is written in :data:`LAYERS`);
* no module named after one model or one combination (``train*``, ``*_train``,
  ``*_production``); no source file longer than ~400 lines;
* every subpackage's ``__init__`` has a docstring that says what it owns and may import;
* the phrase "pair only" appears nowhere in the code;
* the pair and a train are told apart (``isinstance`` with ``GearParams`` or ``Train``) only
  in the few functions of :data:`DESCRIPTION_DISPATCH`, each for a reason it names.

Every rule holds.  The ``KNOWN_*`` sets below, the exceptions a rule tolerates, are all
empty: a new breach fails its test.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: installed package -> folder of the checkout
FOLDERS = {"gearmj": ROOT / "gearmj", "gearmj.analytic": ROOT / "analytic",
           "gearmj.reports": ROOT / "reports"}
#: layers from the bottom up: a module may import its own layer and the ones before it
LAYERS = ("gearmj.analytic", "gearmj.io", "gearmj.model", "gearmj.sim", "gearmj.execution",
          "gearmj.reports", "gearmj.cli")
MAX_LINES = 420

#: import circles that remain (each as the sorted tuple of its modules' last two name parts)
KNOWN_CIRCLE_MEMBERS: frozenset[str] = frozenset()
#: upward imports that remain: (importer, imported)
KNOWN_UPWARD: frozenset[tuple[str, str]] = frozenset()
#: modules still named after one model or combination
KNOWN_NAMES: frozenset[str] = frozenset()
#: files over MAX_LINES, with the length they may not exceed
KNOWN_LONG: dict[str, int] = {}
#: files where a method still refuses a train with "pair only"
KNOWN_PAIR_ONLY: frozenset[str] = frozenset()


def _modules() -> dict[str, Path]:
    mods: dict[str, Path] = {}
    for pkg, folder in FOLDERS.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            mods[".".join([pkg, *parts])] = path
    return mods


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    is_pkg = path.name == "__init__.py"
    base = name if is_pkg else name.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                up = base.split(".")[: len(base.split(".")) - node.level + 1]
                target = ".".join(up) + (f".{node.module}" if node.module else "")
            else:
                target = node.module or ""
            cands = [target] + [f"{target}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            cands = [a.name for a in node.names]
        else:
            continue
        out.update(c for c in cands if c in MODULES and c != name
                   and MODULES[c].name != "__init__.py")
    return out


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(name: str) -> int:
    best = max((p for p in LAYERS if name == p or name.startswith(p + ".")), key=len,
               default=None)
    return LAYERS.index(best) if best else -1


def test_the_walk_sees_the_whole_package():
    assert len(MODULES) > 150
    assert "gearmj.analytic.lti.system" in GRAPH["gearmj.analytic.lti.frf"]
    assert "gearmj.sim.kernel" in GRAPH["gearmj.sim.runner"]


def test_no_import_circles():
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    circles: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in GRAPH:
        if v not in index:
            visit(v)
    members = {".".join(m.split(".")[-2:]) for c in circles for m in c}
    assert members <= KNOWN_CIRCLE_MEMBERS, sorted(members - KNOWN_CIRCLE_MEMBERS)
    assert members == KNOWN_CIRCLE_MEMBERS, ("mended, shorten the list",
                                             sorted(KNOWN_CIRCLE_MEMBERS - members))


def test_no_layer_imports_one_above_it():
    bad = {(m, t) for m, targets in GRAPH.items() for t in targets if _layer(t) > _layer(m)}
    assert bad == KNOWN_UPWARD, (sorted(bad - KNOWN_UPWARD), sorted(KNOWN_UPWARD - bad))


def test_module_names_and_sizes():
    pattern = re.compile(r"^(train\w*|\w+_train|\w+_production)$")
    named = {n for n, p in MODULES.items() if pattern.match(p.stem)}
    assert named == KNOWN_NAMES, (sorted(named - KNOWN_NAMES), sorted(KNOWN_NAMES - named))
    long = {n: len(p.read_text().splitlines()) for n, p in MODULES.items()}
    over = {n: k for n, k in long.items() if k > MAX_LINES}
    assert set(over) == set(KNOWN_LONG), over
    assert all(over[n] <= KNOWN_LONG[n] for n in over), over


@pytest.mark.parametrize("name", sorted(n for n, p in MODULES.items()
                                        if p.name == "__init__.py" and n != "gearmj"))
def test_every_subpackage_says_what_it_owns(name):
    doc = ast.get_docstring(ast.parse(MODULES[name].read_text())) or ""
    assert len(doc) > 80, name


def test_no_pair_only_phrase():
    hits = {str(p.relative_to(ROOT)) for p in MODULES.values()
            if "pair only" in p.read_text().lower()}
    assert hits == KNOWN_PAIR_ONLY, hits


#: the functions that tell the packaged pair from a train, and why each must.  Everything
#: else takes either description through them (the pair's structure is its one-mesh train,
#: ``schema.as_train``); a new one fails here, a mended one must leave the list.
DESCRIPTION_DISPATCH: dict[tuple[str, str], str] = {
    ("gearmj.analytic.description.schema", "as_train"): "the pair's one-mesh train view",
    ("gearmj.model.build", "compile_description"): "the pair's MJCF is hand-written",
    ("gearmj.model.build", "with_mesh_stiffness"): "the pair's k_t is a parameter",
    ("gearmj.sim.strategies", "compiled_linear"): "the compiled model's per-process cache",
    ("gearmj.sim.strategies", "compiled_loaded"): "the MJCF's own stiffness actuator",
    ("gearmj.sim.plan", "params"): "a view of the plan's one description",
    ("gearmj.sim.plan", "train"): "a view of the plan's one description",
    ("gearmj.sim.ensemble", "plan_ensemble"): "the type check of its model argument",
    ("gearmj.sim.batchcheck", "plan_production"): "a compiled pair model as the target",
    ("gearmj.sim.batchcheck", "production_check"): "a compiled pair model as the target",
    ("gearmj.cli.model_option", "train"): "a view of the command's one description",
    ("gearmj.cli.loaded_setup", "loaded_case"): "the pair's printed radii are not the radii "
                                                "of its teeth (errata #5): no geometry model",
}


def _description_dispatch() -> set[tuple[str, str]]:
    out: set[tuple[str, str]] = set()
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text())
        for top in ast.walk(tree):
            if not isinstance(top, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(top):
                if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                        and node.func.id == "isinstance" and len(node.args) == 2
                        and {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
                        & {"GearParams", "Train"}):
                    out.add((name, top.name))
    return out


def test_the_pair_and_a_train_are_told_apart_in_few_places():
    found = _description_dispatch()
    assert found == set(DESCRIPTION_DISPATCH), (sorted(found - set(DESCRIPTION_DISPATCH)),
                                                sorted(set(DESCRIPTION_DISPATCH) - found))
