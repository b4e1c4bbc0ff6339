"""The import structure of ``src/tvcfdi``, checked statically from the source (no imports).

Layers, lowest first: lti <- fdi <- tvc <- acc <- sim <- cli, with runtime beside fdi (it may
use neither fdi nor lti). ``tvcfdi`` (the root ``__init__``), ``tvcfdi.errors`` and
``tvcfdi.transfer`` are base modules every layer may import; they import no other tvcfdi module.

How the checker reads the tree
------------------------------
Every ``.py`` file under ``src/tvcfdi`` is parsed with :mod:`ast`. Every import statement counts,
wherever it stands: at module level, inside a function or class, and under
``if TYPE_CHECKING:``. Relative imports are resolved against the importing module (a package's
``__init__`` is its own anchor). ``from P import n`` imports ``P``, and also ``P.n`` when that is
a submodule. ``importlib.import_module("literal")`` and ``__import__("literal")`` count as
imports; a dynamic import of a name the checker cannot read is itself reported, because it would
hide an edge.

Two graphs are built from those statements:

* the *execution* graph, for the layer rules: importing ``a.b.c`` runs ``a/__init__.py`` and
  ``a/b/__init__.py`` first, so a statement naming ``a.b.c`` is an edge to ``a.b.c``, ``a.b`` and
  ``a``, and every module has an edge to its parent package. Importing
  ``tvcfdi.fdi.evaluation`` thus reaches whatever ``tvcfdi/fdi/__init__.py`` imports.
  Imports inside functions count as if they ran (a layer that calls into a higher one at run
  time still depends on it). ``TYPE_CHECKING`` imports count too: they never run, but an
  annotation naming a higher layer's type is still an API dependency on that layer, and a
  TYPE_CHECKING block is no licence to bend the layering. So the layer rules are stricter than
  what a fresh interpreter would load.
* the *cycle* graph: the same statement edges, including those inside functions (a deferred
  import is the usual way a cycle is hidden, not removed), but without the ``TYPE_CHECKING``
  ones: ``if TYPE_CHECKING:`` is the standard, harmless way to name a type for annotations
  without a run-time import, and it never executes. The implicit edge from a module to the
  packages that contain it is left out too (the parents are necessarily initialised first, so
  it never closes a cycle); an explicit ``from tvcfdi.fdi import x`` inside ``tvcfdi.fdi.y``
  does count.

Known defects (issue 10) are allow-listed exactly: the tests fail on any new violation and on any
allow-list entry that no longer occurs, so the lists can only shrink.
"""

from __future__ import annotations

import ast
import textwrap
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = "tvcfdi"
SRC = Path(__file__).resolve().parents[1] / "src"

# each layer, and the layers it must never reach (directly or through anything it imports)
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "tvcfdi.lti": ("tvcfdi.fdi", "tvcfdi.runtime", "tvcfdi.tvc", "tvcfdi.plant", "tvcfdi.acc",
                   "tvcfdi.sim", "tvcfdi.campaign", "tvcfdi.report", "tvcfdi.codegen",
                   "tvcfdi.cli"),
    # the design library must not depend on the runtime layer
    "tvcfdi.fdi": ("tvcfdi.runtime", "tvcfdi.tvc", "tvcfdi.plant", "tvcfdi.acc", "tvcfdi.sim",
                   "tvcfdi.campaign", "tvcfdi.report", "tvcfdi.codegen", "tvcfdi.cli"),
    # runtime runs designed banks on numpy/scipy/numba alone: no design library, no lti
    "tvcfdi.runtime": ("tvcfdi.fdi", "tvcfdi.lti", "tvcfdi.tvc", "tvcfdi.plant", "tvcfdi.acc",
                       "tvcfdi.sim", "tvcfdi.campaign", "tvcfdi.report", "tvcfdi.codegen",
                       "tvcfdi.cli"),
    "tvcfdi.tvc": ("tvcfdi.plant", "tvcfdi.acc", "tvcfdi.sim", "tvcfdi.campaign",
                   "tvcfdi.report", "tvcfdi.codegen", "tvcfdi.cli"),
    # the nonlinear physics: parameters from tvc, nothing of the controller or the runner
    "tvcfdi.plant": ("tvcfdi.acc", "tvcfdi.sim", "tvcfdi.campaign", "tvcfdi.report",
                     "tvcfdi.codegen", "tvcfdi.cli"),
    # the embedded controller knows its gains, not the plant it drives
    "tvcfdi.acc": ("tvcfdi.plant", "tvcfdi.sim", "tvcfdi.campaign", "tvcfdi.report",
                   "tvcfdi.codegen", "tvcfdi.cli"),
    "tvcfdi.sim": ("tvcfdi.campaign", "tvcfdi.report", "tvcfdi.codegen", "tvcfdi.cli"),
    # Monte Carlo on dask: the simulator and everything below it, never figures or the CLI
    "tvcfdi.campaign": ("tvcfdi.report", "tvcfdi.codegen", "tvcfdi.cli"),
    # figures and reports: anything below them, never the command line
    "tvcfdi.report": ("tvcfdi.codegen", "tvcfdi.cli"),
    # C export of a filter file: the runtime layer alone (a generated filter depends on no
    # design numerics and no TVC model)
    "tvcfdi.codegen": ("tvcfdi.fdi", "tvcfdi.lti", "tvcfdi.tvc", "tvcfdi.plant", "tvcfdi.acc",
                       "tvcfdi.sim", "tvcfdi.campaign", "tvcfdi.report", "tvcfdi.cli"),
}
TOP = "tvcfdi.cli"  # nothing outside it may import it
ENTRY_POINTS = ("tvcfdi.__main__",)  # `python -m tvcfdi`: part of the command line
# anyone may import them; they import no tvcfdi module (transfer: the one structure rule that
# fdi and runtime share)
BASE_MODULES = ("tvcfdi", "tvcfdi.errors", "tvcfdi.transfer")

# Private names a module may take from another: none (the last ones, fdi.analysis borrowing from
# fdi.synthesis, went with issue 10). Entries would be (importer, providing module, name).
ALLOWED_PRIVATE_IMPORTS: frozenset[tuple[str, str, str]] = frozenset()

# Deliberate, dated exceptions to a layer rule: (module, forbidden layer it may reach). The old
# path tvcfdi.fdi.evaluation re-exports tvcfdi.runtime for one release (removed in tvcfdi 0.3);
# no other fdi module reaches runtime, and nothing in fdi imports the alias.
ALLOWED_LAYER_EXCEPTIONS: frozenset[tuple[str, str]] = frozenset({
    ("tvcfdi.fdi.evaluation", "tvcfdi.runtime"),
})

# Import cycles allowed: none (fdi.analysis and fdi.synthesis no longer import each other).
# An entry would be the exact set of modules of one cycle (a strongly connected component).
ALLOWED_CYCLES: frozenset[frozenset[str]] = frozenset()


# --- the checker -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Edge:
    """One module named by one import statement (or literal dynamic import)."""

    importer: str
    target: str
    line: int
    type_only: bool  # under ``if TYPE_CHECKING:``


@dataclass(frozen=True)
class PrivateUse:
    """``_name`` of module ``provider`` taken by module ``importer``."""

    importer: str
    provider: str
    name: str
    line: int


@dataclass(frozen=True)
class Scan:
    modules: frozenset[str]
    packages: frozenset[str]
    edges: tuple[Edge, ...]
    private: tuple[PrivateUse, ...]
    problems: tuple[str, ...]  # imports the checker could not resolve or follow


def _in(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def _ancestors(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _module_names(src: Path, package: str) -> dict[str, tuple[Path, bool]]:
    """Module name -> (file, is a package ``__init__``) for every .py file of ``package``."""
    out = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts.pop()
        if all(p.isidentifier() for p in parts):
            out[".".join(parts)] = (path, is_package)
    return out


class _ModuleVisitor:
    """Collects the import edges, private-name uses and problems of one module."""

    def __init__(self, module: str, is_package: bool, modules: frozenset[str], package: str):
        self.module, self.is_package = module, is_package
        self.modules, self.package = modules, package
        self.edges: list[Edge] = []
        self.private: list[PrivateUse] = []
        self.problems: list[str] = []
        self.bindings: dict[str, str] = {}  # local name -> tvcfdi module it is bound to

    def ours(self, name: str) -> bool:
        return _in(name, self.package)

    def edge(self, target: str, node: ast.AST, type_only: bool) -> None:
        if self.ours(target):
            self.edges.append(Edge(self.module, target, node.lineno, type_only))

    def resolve(self, level: int, name: str | None, node: ast.AST) -> str | None:
        if level == 0:
            return name
        base = self.module.split(".")
        if not self.is_package:
            base.pop()
        if level - 1 >= len(base):
            self.problems.append(f"{self.module}:{node.lineno}: relative import beyond the top")
            return None
        base = base[: len(base) - (level - 1)]
        return ".".join(base + ([name] if name else []))

    def visit(self, node: ast.AST, type_only: bool = False) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            self.visit(node.test, type_only)
            for child in node.body:
                self.visit(child, True)
            for child in node.orelse:
                self.visit(child, type_only)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                self.edge(alias.name, node, type_only)
                if self.ours(alias.name):
                    bound = alias.asname or alias.name.split(".")[0]
                    self.bindings[bound] = alias.name if alias.asname else bound
        elif isinstance(node, ast.ImportFrom):
            self.visit_from(node, type_only)
        elif isinstance(node, ast.Call):
            self.visit_call(node, type_only)
        for child in ast.iter_child_nodes(node):
            self.visit(child, type_only)

    def visit_from(self, node: ast.ImportFrom, type_only: bool) -> None:
        source = self.resolve(node.level, node.module, node)
        if source is None or not self.ours(source):
            return
        self.edge(source, node, type_only)
        for alias in node.names:
            sub = f"{source}.{alias.name}"
            if sub in self.modules:
                self.edge(sub, node, type_only)
                self.bindings[alias.asname or alias.name] = sub
                inside = _in(self.module, source)  # a package's own private submodule
                if _is_private(alias.name) and not inside:
                    self.private.append(PrivateUse(self.module, source, alias.name, node.lineno))
            elif _is_private(alias.name) and source != self.module:
                self.private.append(PrivateUse(self.module, source, alias.name, node.lineno))

    def visit_call(self, node: ast.Call, type_only: bool) -> None:
        func = node.func
        name = func.id if isinstance(func, ast.Name) else (
            func.attr if isinstance(func, ast.Attribute) else None)
        if name not in ("import_module", "__import__"):
            return
        arg = node.args[0] if node.args else None
        relative_package = any(k.arg == "package" for k in node.keywords)
        if (isinstance(arg, ast.Constant) and isinstance(arg.value, str)
                and not arg.value.startswith(".") and not relative_package):
            self.edge(arg.value, node, type_only)
        else:
            self.problems.append(f"{self.module}:{node.lineno}: dynamic import the checker "
                                 "cannot follow (use a literal absolute module name)")

    def attribute_uses(self, tree: ast.AST) -> None:
        """``mod._name`` where ``mod`` is bound to a tvcfdi module by an import."""
        for node in ast.walk(tree):
            if not isinstance(node, ast.Attribute):
                continue
            attrs = []
            root: ast.expr = node
            while isinstance(root, ast.Attribute):
                attrs.append(root.attr)
                root = root.value
            if not isinstance(root, ast.Name) or root.id not in self.bindings:
                continue
            current = self.bindings[root.id]
            for attr in reversed(attrs):
                if f"{current}.{attr}" in self.modules:
                    current = f"{current}.{attr}"
                    continue
                if _is_private(attr) and current != self.module:
                    self.private.append(PrivateUse(self.module, current, attr, node.lineno))
                break


def scan(src: Path, package: str = PACKAGE) -> Scan:
    """Parse every module of ``package`` under ``src`` (a source root such as ``src/``)."""
    files = _module_names(src, package)
    modules = frozenset(files)
    edges, private, problems = [], [], []
    for module, (path, is_package) in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        visitor = _ModuleVisitor(module, is_package, modules, package)
        visitor.visit(tree)
        visitor.attribute_uses(tree)
        edges += visitor.edges
        private += visitor.private
        problems += visitor.problems
    packages = frozenset(m for m, (_, is_package) in files.items() if is_package)
    return Scan(modules, packages, tuple(edges), tuple(dict.fromkeys(private)), tuple(problems))


def execution_graph(s: Scan) -> dict[str, set[str]]:
    """What importing each module may run: its targets, their parents, its own parent."""
    graph: dict[str, set[str]] = {m: set(_ancestors(m)[-1:]) for m in s.modules}
    for e in s.edges:
        graph.setdefault(e.importer, set()).update([e.target, *_ancestors(e.target)])
    for targets in list(graph.values()):
        for t in targets:
            graph.setdefault(t, set(_ancestors(t)[-1:]))
    for m in graph:
        graph[m].discard(m)
    return graph


def cycle_graph(s: Scan) -> dict[str, set[str]]:
    """Run-time import statements; parents the importer already sits in are left out."""
    graph: dict[str, set[str]] = {m: set() for m in s.modules}
    for e in s.edges:
        if e.type_only:
            continue
        own = {e.importer, *_ancestors(e.importer)}
        implicit = [a for a in _ancestors(e.target) if a not in own]
        graph.setdefault(e.importer, set()).update(t for t in [e.target, *implicit]
                                                   if t != e.importer)
    return graph


def _paths(graph: dict[str, set[str]], start: str) -> dict[str, list[str]]:
    """Every module reachable from ``start``, with one shortest import chain to it."""
    parent: dict[str, str | None] = {start: None}
    queue = deque([start])
    while queue:
        m = queue.popleft()
        for t in sorted(graph.get(m, ())):
            if t not in parent:
                parent[t] = m
                queue.append(t)
    out = {}
    for m in parent:
        chain, x = [], m
        while x is not None:
            chain.append(x)
            x = parent[x]
        out[m] = chain[::-1]
    return out


def reach(s: Scan, start: str) -> dict[str, list[str]]:
    return _paths(execution_graph(s), start)


def layer_modules(s: Scan, layer: str) -> list[str]:
    return sorted(m for m in s.modules if _in(m, layer))


def layer_violations(s: Scan, layer: str, forbidden: tuple[str, ...]) -> list[str]:
    """One import chain per (module of ``layer``, forbidden module it reaches)."""
    graph = execution_graph(s)
    out = []
    for start in layer_modules(s, layer):
        for reached, chain in _paths(graph, start).items():
            if any(_in(reached, f) for f in forbidden):
                out.append(" -> ".join(chain))
    return out


def top_violations(s: Scan) -> list[str]:
    graph = execution_graph(s)
    return [" -> ".join(chain) for start in sorted(s.modules)
            if not _in(start, TOP) and start not in ENTRY_POINTS
            for reached, chain in _paths(graph, start).items() if _in(reached, TOP)]


def base_violations(s: Scan) -> list[str]:
    return sorted(f"{e.importer}:{e.line} imports {e.target}" for e in s.edges
                  if e.importer in BASE_MODULES)


def unclassified(s: Scan) -> list[str]:
    layers = (*FORBIDDEN, TOP)
    return sorted(m for m in s.modules if m not in BASE_MODULES and m not in ENTRY_POINTS
                  and not any(_in(m, layer) for layer in layers))


def private_imports(s: Scan) -> set[tuple[str, str, str]]:
    return {(p.importer, p.provider, p.name) for p in s.private}


def cycles(s: Scan) -> set[frozenset[str]]:
    """The strongly connected components (more than one module) of the cycle graph."""
    graph = cycle_graph(s)
    nodes = set(graph).union(*graph.values())
    reached = {m: set(_paths(graph, m)) for m in nodes}
    return {frozenset(n for n in reached[m] if m in reached[n]) for m in nodes
            if any(m in reached[n] for n in reached[m] if n != m)}


def against_allow_list(found: set, allowed: frozenset) -> tuple[list, list]:
    """(new violations, stale allow-list entries)."""
    return sorted(found - allowed, key=repr), sorted(allowed - found, key=repr)


# --- the rules, on src/tvcfdi --------------------------------------------------------------------

@pytest.fixture(scope="module")
def tree() -> Scan:
    assert (SRC / PACKAGE / "__init__.py").is_file(), SRC
    return scan(SRC)


def test_every_import_can_be_followed(tree):
    assert tree.problems == ()


def test_every_module_belongs_to_a_layer(tree):
    assert unclassified(tree) == [], "add the module to a layer of FORBIDDEN, or to BASE_MODULES"


def _excepted(chain: str) -> tuple[str, str] | None:
    """The allowed exception a violation chain falls under, if any."""
    modules = chain.split(" -> ")
    for start, target in ALLOWED_LAYER_EXCEPTIONS:
        if modules[0] == start and _in(modules[-1], target):
            return start, target
    return None


@pytest.mark.parametrize("layer", list(FORBIDDEN))
def test_layer_does_not_reach_higher_layers(tree, layer):
    assert layer_modules(tree, layer), f"no module in {layer}: the rule would check nothing"
    bad = [c for c in layer_violations(tree, layer, FORBIDDEN[layer]) if _excepted(c) is None]
    assert bad == [], f"{layer} reaches a forbidden layer:\n" + "\n".join(bad)


def test_layer_exceptions_are_exact():
    tree = scan(SRC)
    used = {_excepted(c) for layer in FORBIDDEN
            for c in layer_violations(tree, layer, FORBIDDEN[layer])} - {None}
    assert used == set(ALLOWED_LAYER_EXCEPTIONS), "stale entry in ALLOWED_LAYER_EXCEPTIONS"
    # only the alias itself: no other module of its layer may go through it
    graph = execution_graph(tree)
    for start, _ in ALLOWED_LAYER_EXCEPTIONS:
        importers = sorted(m for m, targets in graph.items() if start in targets and m != start)
        assert importers == [], f"{importers} import the deprecated {start}"


def test_nothing_outside_cli_imports_cli(tree):
    assert TOP in tree.modules
    bad = top_violations(tree)
    assert bad == [], "\n".join(bad)


def test_base_modules_import_no_tvcfdi_module(tree):
    assert set(BASE_MODULES) <= tree.modules
    assert base_violations(tree) == []


def test_no_private_names_taken_from_other_modules(tree):
    new, stale = against_allow_list(private_imports(tree), ALLOWED_PRIVATE_IMPORTS)
    assert new == [], "private names imported from another module (make them public)"
    assert stale == [], "no longer imported: remove from ALLOWED_PRIVATE_IMPORTS"


def test_no_import_cycles(tree):
    new, stale = against_allow_list(cycles(tree), ALLOWED_CYCLES)
    assert new == [], "import cycles among tvcfdi modules"
    assert stale == [], "cycle gone or changed: update ALLOWED_CYCLES"


# --- the checker can fail: synthetic trees with one violation each ------------------------------

def _write(root: Path, files: dict[str, str]) -> Scan:
    files = {"tvcfdi/__init__.py": "", **files}
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return scan(root)


def test_self_test_relative_imports_resolve(tmp_path):
    s = _write(tmp_path, {
        "tvcfdi/fdi/__init__.py": "from . import model\nfrom .analysis import f\n",
        "tvcfdi/fdi/model.py": "",
        "tvcfdi/fdi/analysis.py": "from ..lti import ss\nfrom .model import M\nf = 1\n",
        "tvcfdi/lti/__init__.py": "",
        "tvcfdi/lti/ss.py": "",
    })
    edges = {(e.importer, e.target) for e in s.edges}
    assert edges == {
        ("tvcfdi.fdi", "tvcfdi.fdi"), ("tvcfdi.fdi", "tvcfdi.fdi.model"),
        ("tvcfdi.fdi", "tvcfdi.fdi.analysis"),
        ("tvcfdi.fdi.analysis", "tvcfdi.lti"), ("tvcfdi.fdi.analysis", "tvcfdi.lti.ss"),
        ("tvcfdi.fdi.analysis", "tvcfdi.fdi.model"),
    }
    assert s.problems == ()


def test_self_test_direct_violation(tmp_path):
    s = _write(tmp_path, {
        "tvcfdi/lti/__init__.py": "",
        "tvcfdi/lti/ss.py": "import tvcfdi.fdi.model as m\n",
        "tvcfdi/fdi/__init__.py": "",
        "tvcfdi/fdi/model.py": "",
    })
    bad = layer_violations(s, "tvcfdi.lti", FORBIDDEN["tvcfdi.lti"])
    assert "tvcfdi.lti.ss -> tvcfdi.fdi.model" in bad
    assert layer_violations(s, "tvcfdi.fdi", FORBIDDEN["tvcfdi.fdi"]) == []


def test_self_test_violation_through_a_parent_init(tmp_path):
    # acc imports only tvc.params, which is allowed, but importing it runs tvc/__init__.py
    s = _write(tmp_path, {
        "tvcfdi/acc/__init__.py": "",
        "tvcfdi/acc/cascade.py": "from tvcfdi.tvc.params import P\n",
        "tvcfdi/tvc/__init__.py": "from tvcfdi.tvc.bank import b\n",
        "tvcfdi/tvc/params.py": "P = 1\n",
        "tvcfdi/tvc/bank.py": "from ..sim import linear\nb = 1\n",
        "tvcfdi/sim/__init__.py": "",
        "tvcfdi/sim/linear.py": "",
    })
    bad = layer_violations(s, "tvcfdi.acc", FORBIDDEN["tvcfdi.acc"])
    assert "tvcfdi.acc.cascade -> tvcfdi.tvc -> tvcfdi.tvc.bank -> tvcfdi.sim.linear" in bad
    # and the module's own parent runs as well: tvc.params reaches sim via tvc/__init__.py
    assert "tvcfdi.tvc.bank" in reach(s, "tvcfdi.tvc.params")


def test_self_test_function_level_and_type_checking_imports_count(tmp_path):
    s = _write(tmp_path, {
        "tvcfdi/runtime/__init__.py": """\
            from typing import TYPE_CHECKING
            if TYPE_CHECKING:
                from tvcfdi.lti.ss import StateSpace
            def run():
                from tvcfdi.fdi import evaluation
            """,
        "tvcfdi/lti/__init__.py": "",
        "tvcfdi/lti/ss.py": "",
        "tvcfdi/fdi/__init__.py": "",
        "tvcfdi/fdi/evaluation.py": "",
    })
    bad = layer_violations(s, "tvcfdi.runtime", FORBIDDEN["tvcfdi.runtime"])
    assert "tvcfdi.runtime -> tvcfdi.lti.ss" in bad
    assert "tvcfdi.runtime -> tvcfdi.fdi.evaluation" in bad
    assert {e.target: e.type_only for e in s.edges} == {
        "tvcfdi.lti.ss": True, "tvcfdi.fdi": False, "tvcfdi.fdi.evaluation": False}


def test_self_test_cli_and_base_rules(tmp_path):
    s = _write(tmp_path, {
        "tvcfdi/errors.py": "import tvcfdi.lti\n",
        "tvcfdi/lti/__init__.py": "",
        "tvcfdi/cli.py": "from tvcfdi.sim import linear\n",
        "tvcfdi/sim/__init__.py": "",
        "tvcfdi/sim/linear.py": "def f():\n    import tvcfdi.cli\n",
    })
    assert top_violations(s) == ["tvcfdi.sim.linear -> tvcfdi.cli"]
    assert base_violations(s) == ["tvcfdi.errors:1 imports tvcfdi.lti"]


def test_self_test_unclassified_module_and_dynamic_imports(tmp_path):
    s = _write(tmp_path, {
        "tvcfdi/plugins.py": """\
            import importlib
            importlib.import_module("tvcfdi.cli")
            importlib.import_module(NAME)
            """,
        "tvcfdi/cli.py": "",
    })
    assert unclassified(s) == ["tvcfdi.plugins"]
    assert [e.target for e in s.edges] == ["tvcfdi.cli"]
    assert len(s.problems) == 1 and "tvcfdi.plugins:3: dynamic import" in s.problems[0]


def test_self_test_private_names(tmp_path):
    s = _write(tmp_path, {
        "tvcfdi/fdi/__init__.py": "from . import _impl\n",
        "tvcfdi/fdi/_impl.py": "",
        "tvcfdi/fdi/synthesis.py": "from ._impl import x\n_a = _b = _c = _d = 1\n",
        "tvcfdi/fdi/analysis.py": """\
            from .synthesis import _a, __all__, public
            from tvcfdi.fdi import synthesis
            import tvcfdi.fdi.synthesis as syn
            import tvcfdi.fdi.synthesis
            def f():
                return synthesis._b, syn._c, tvcfdi.fdi.synthesis._d, synthesis.__doc__
            """,
        "tvcfdi/tvc/__init__.py": "from tvcfdi.fdi import _impl\n",
    })
    assert private_imports(s) == {
        ("tvcfdi.fdi.analysis", "tvcfdi.fdi.synthesis", "_a"),
        ("tvcfdi.fdi.analysis", "tvcfdi.fdi.synthesis", "_b"),
        ("tvcfdi.fdi.analysis", "tvcfdi.fdi.synthesis", "_c"),
        ("tvcfdi.fdi.analysis", "tvcfdi.fdi.synthesis", "_d"),
        ("tvcfdi.tvc", "tvcfdi.fdi", "_impl"),  # a package-private module, from outside
    }


def test_self_test_cycles(tmp_path):
    s = _write(tmp_path, {
        # package <-> its submodules through the implicit parent import: no cycle
        "tvcfdi/fdi/__init__.py": "from .analysis import f\n",
        # a deferred import still closes a cycle
        "tvcfdi/fdi/analysis.py": "from .synthesis import g\nf = 1\n",
        "tvcfdi/fdi/synthesis.py": "def g():\n    from .analysis import f\n",
        # a TYPE_CHECKING import does not
        "tvcfdi/lti/__init__.py": "",
        "tvcfdi/lti/a.py": "from .b import B\nclass A: ...\n",
        "tvcfdi/lti/b.py": "from typing import TYPE_CHECKING\n"
                           "if TYPE_CHECKING:\n    from .a import A\nclass B: ...\n",
        # an explicit import of the own package's __init__ does; a missing module is a dead end
        "tvcfdi/tvc/__init__.py": "from .model import m\nimport tvcfdi.tvc.gone\n",
        "tvcfdi/tvc/model.py": "from tvcfdi.tvc import m\n",
    })
    assert cycles(s) == {frozenset({"tvcfdi.fdi.analysis", "tvcfdi.fdi.synthesis"}),
                         frozenset({"tvcfdi.tvc", "tvcfdi.tvc.model"})}


def test_self_test_allow_lists_only_shrink():
    found = {("a", "b", "_x"), ("a", "b", "_new")}
    allowed = frozenset({("a", "b", "_x"), ("a", "b", "_gone")})
    assert against_allow_list(found, allowed) == ([("a", "b", "_new")], [("a", "b", "_gone")])
    assert against_allow_list(set(allowed), allowed) == ([], [])
