"""The layer table of docs/architecture.md, enforced on every import of the package.

``ALLOWED`` below is the one copy of the table in code: every package (a folder or a top-level
module of ``eorinfer/``) may import only itself and the packages listed for it. Imports inside
functions and under ``TYPE_CHECKING`` count like module-level ones. The docs show the same
table (checked by :func:`test_docs_show_the_same_table`). A call ``importlib.import_module``
with a literal module name counts as an import too.

Within one package (a row of the table), the modules import each other without cycles
(:func:`import_cycles`: every import at any depth, ``TYPE_CHECKING`` and importlib ones
included; ``CYCLES_ALLOWED`` lists the known exceptions, none today), the sampler factory
does not import ``eorinfer.samplers`` back, and no function is longer than
``MAX_FUNCTION_LINES`` lines. Whole configurations are read at the pipeline and CLI layers
only (#22 item 2): no module below them except ``config/`` mentions ``AnalysisConfig``
(:func:`config_mentions`; ``STILL_TO_MOVE`` lists the modules not moved yet, none today). Each
checker is first run on a deliberately bad synthetic tree.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "eorinfer"
DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"

BASE = ("_typing", "_version", "errors", "utils", "config", "products")
PHYSICS = ("geometry", "sky", "beam", "drift", "signal", "foreground", "design", "simulate")

#: layer of each package (the order is the import order: a layer imports only layers above it
#: in this list, and within the physics layer only as ``ALLOWED`` says)
LAYER: dict[str, str] = {
    **{p: "base" for p in BASE}, "eorinfer": "base", **{p: "physics" for p in PHYSICS},
    "results": "results", "inference": "inference", "samplers": "samplers",
    "report": "report", "pipeline": "pipeline", "cli": "cli", "__main__": "cli",
}

#: package -> the other packages it may import (the table of docs/architecture.md)
ALLOWED: dict[str, tuple[str, ...]] = {
    "_typing": (),
    "_version": (),
    "errors": (),
    "utils": ("_typing", "_version", "errors"),
    "config": ("_typing", "_version", "errors", "utils"),
    "products": ("_typing", "_version", "errors", "utils", "config"),
    "eorinfer": ("_version",),
    "geometry": BASE,
    "sky": BASE + ("geometry",),
    "beam": BASE + ("geometry", "sky"),
    "drift": BASE + ("geometry", "sky", "beam"),
    "signal": BASE,
    "foreground": BASE,
    "design": BASE + ("geometry", "sky", "beam", "drift", "foreground"),
    "simulate": BASE + ("geometry", "sky", "beam", "drift", "foreground", "signal"),
    "results": BASE,
    "inference": BASE + PHYSICS + ("results",),
    "samplers": BASE + ("results", "inference"),
    "report": BASE + PHYSICS + ("results", "inference"),
    "pipeline": BASE + PHYSICS + ("results", "inference", "samplers", "report"),
    "cli": BASE + PHYSICS + ("results", "inference", "samplers", "report", "pipeline"),
    "__main__": ("cli",),
}

#: upward imports still present, each with who removes it; an entry that no longer matches an
#: import fails the test, so the list only shrinks
TEMPORARY_ALLOWED: dict[tuple[str, str], str] = {
    # (empty since 0.2.0 removed the ``eorinfer.inference.fit`` alias, #22)
}

#: third-party packages that only these places may import (a package or one file)
THIRD_PARTY_OWNERS: dict[str, tuple[str, ...]] = {
    "matplotlib": ("report",),
    "corner": ("report",),
    "emcee": ("samplers/emcee.py",),
    "dynesty": ("samplers/dynesty.py",),
    "ultranest": ("samplers/ultranest.py",),
    "nautilus": ("samplers/nautilus.py",),
    "arviz": ("results", "products"),
}


def package_of(rel: Path) -> str:
    """The table row of a file ``rel`` relative to the ``eorinfer/`` folder."""
    if len(rel.parts) == 1:
        name = rel.stem
        return "eorinfer" if name == "__init__" else name
    return rel.parts[0]


def _raw_imports(path: Path, rel: Path) -> Iterator[tuple[int, str, tuple[str, ...]]]:
    """``(line, absolute module, names)`` of every import in a file, at any depth.

    ``names`` are those of a ``from module import names`` (empty for ``import module``). A call
    ``importlib.import_module("literal")`` (or ``import_module`` imported from importlib,
    or ``__import__``) with a literal absolute name counts as ``import literal``.
    """
    here = ["eorinfer", *rel.parts[:-1]]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, ()
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(here[:len(here) - node.level + 1])
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            yield node.lineno, module, tuple(alias.name for alias in node.names)
        elif isinstance(node, ast.Call) and node.args:
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            arg = node.args[0]
            if (name in ("import_module", "__import__") and isinstance(arg, ast.Constant)
                    and isinstance(arg.value, str) and not arg.value.startswith(".")):
                yield node.lineno, arg.value, ()


def imported_modules(path: Path, rel: Path) -> Iterator[tuple[int, str]]:
    """``(line, absolute module name)`` of every import in a file, at any depth."""
    for line, module, names in _raw_imports(path, rel):
        if module == "eorinfer" and names:  # ``from eorinfer import x``: x may be a package
            for name in names:
                yield line, f"eorinfer.{name}"
        else:
            yield line, module


def target_package(module: str) -> str | None:
    """The table row an absolute module name belongs to (None: not eorinfer)."""
    parts = module.split(".")
    if parts[0] != "eorinfer":
        return None
    if len(parts) == 1 or parts[1] not in LAYER:
        return "eorinfer"
    return parts[1]


def layer_violations(root: Path, allowed: dict[str, tuple[str, ...]] = ALLOWED,
                     temporary: dict[tuple[str, str], str] | None = None) -> list[str]:
    """Every import under ``root`` (an ``eorinfer/`` folder) that the table forbids.

    Returns lines ``path:line imports module (layer X may not import layer Y)``; a file in a
    package missing from the table is reported too.
    """
    temporary = {} if temporary is None else temporary
    bad = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        src = package_of(rel)
        if src not in allowed:
            bad.append(f"{rel}: package {src!r} is not in the layer table")
            continue
        for line, module in imported_modules(path, rel):
            dst = target_package(module)
            if dst is None or dst == src or dst in allowed[src]:
                continue
            if (rel.as_posix(), module) in temporary:
                continue
            bad.append(f"{rel.as_posix()}:{line} imports {module} "
                       f"(layer {src} may not import layer {dst})")
    return bad


def test_whole_package_follows_the_layer_table():
    bad = layer_violations(PKG, temporary=TEMPORARY_ALLOWED)
    assert not bad, "\n".join(bad)


def test_temporary_allowances_are_still_needed():
    present = {(path.relative_to(PKG).as_posix(), module)
               for path in PKG.rglob("*.py")
               for _, module in imported_modules(path, path.relative_to(PKG))}
    stale = [f"{p} -> {m} ({why})" for (p, m), why in TEMPORARY_ALLOWED.items()
             if (p, m) not in present]
    assert not stale, "remove from TEMPORARY_ALLOWED: " + "; ".join(stale)


# ------------------------------------------------------------- whole configurations stay up

#: layers that read a whole configuration (``AnalysisConfig``); below them code takes sections
#: (``cfg.beam``, ``cfg.design``...), frozen dataclasses of resolved values or objects
CONFIG_LAYERS = ("pipeline", "cli")

#: modules below the pipeline layer that still mention ``AnalysisConfig``, each with who moves
#: it; an entry that no longer mentions it (or is gone) fails
#: :func:`test_still_to_move_is_still_needed`, so the list only shrinks
STILL_TO_MOVE: dict[str, str] = {
    # (empty: the design side moved to pipeline.assemble_design / assemble_noise /
    # assemble_simulate, the inference side to pipeline.problem / observed_data /
    # measured_data / checks, #22 item 2)
}

_CONFIG_NAME = re.compile(r"\bAnalysisConfig\b")


def config_mentions(root: Path) -> dict[str, list[int]]:
    """Lines mentioning ``AnalysisConfig`` in every module below :data:`CONFIG_LAYERS`.

    Any mention counts: an import (at module level, in a function or under
    ``TYPE_CHECKING``), an annotation (also a string one), a docstring or a comment. The
    ``config`` package, which defines the class, is exempt.

    Returns
    -------
    dict
        ``{path relative to root: [line numbers]}`` of the modules that mention it.
    """
    found: dict[str, list[int]] = {}
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        pkg = package_of(rel)
        if pkg == "config" or LAYER.get(pkg) in CONFIG_LAYERS:
            continue
        lines = [i for i, text in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
                 if _CONFIG_NAME.search(text)]
        if lines:
            found[rel.as_posix()] = lines
    return found


def test_no_module_below_the_pipeline_takes_a_whole_configuration():
    bad = [f"{p}:{','.join(map(str, lines))} mentions AnalysisConfig (take the sections it "
           "reads, or move the configuration assembler to eorinfer/pipeline/)"
           for p, lines in config_mentions(PKG).items() if p not in STILL_TO_MOVE]
    assert not bad, "\n".join(bad)


def test_still_to_move_is_still_needed():
    found = config_mentions(PKG)
    stale = [f"{p} ({who})" for p, who in STILL_TO_MOVE.items() if p not in found]
    assert not stale, "remove from STILL_TO_MOVE: " + "; ".join(stale)


def test_config_mention_checker_flags_every_kind_of_mention(tmp_path):
    """A synthetic tree: imports, annotations and prose below the pipeline are found; the
    pipeline, the CLI and ``config`` itself, and a longer name, are not."""
    root = tmp_path / "eorinfer"
    _write(root, "config/__init__.py", "class AnalysisConfig:\n    pass\n")
    _write(root, "beam/factory.py", """\
        from typing import TYPE_CHECKING

        if TYPE_CHECKING:
            from eorinfer.config import AnalysisConfig


        def make(cfg: AnalysisConfig):
            return cfg
        """)
    _write(root, "design/run.py", """\
        def run(cfg: "AnalysisConfig"):
            \"\"\"Design.

            Parameters
            ----------
            cfg : AnalysisConfig
            \"\"\"
            import eorinfer.config as c
            return c.AnalysisConfig
        """)
    _write(root, "simulate.py", "# takes an AnalysisConfig\n")
    _write(root, "sky/model.py", "class MyAnalysisConfigLike:\n    pass\n")
    _write(root, "pipeline/assemble.py", "from eorinfer.config import AnalysisConfig\n")
    _write(root, "cli/run.py", "from eorinfer.config import AnalysisConfig\n")
    _write(root, "__main__.py", "from eorinfer.config import AnalysisConfig\n")
    assert config_mentions(root) == {"beam/factory.py": [4, 7], "design/run.py": [1, 6, 9],
                                     "simulate.py": [1]}
    # taking sections instead leaves the tree clean
    _write(root, "beam/factory.py", "def make(bcfg):\n    return bcfg\n")
    _write(root, "design/run.py", "def run(array, design):\n    return array, design\n")
    (root / "simulate.py").write_text("# takes the [freqs] and [sky] sections\n")
    assert config_mentions(root) == {}


# ----------------------------------------------------------------------------- import cycles

#: import cycles between the modules of one package that are still present, each naming the
#: issue that removes it (sorted module names -> issue); an entry that is no longer a cycle
#: fails :func:`test_cycle_allowances_are_still_needed`, so the list only shrinks
CYCLES_ALLOWED: dict[tuple[str, ...], str] = {}

#: longest function (``def`` line to last line, docstring included)
MAX_FUNCTION_LINES = 80


def module_name(rel: Path) -> str:
    """Dotted name of the module in file ``rel`` relative to the ``eorinfer/`` folder."""
    parts = rel.with_suffix("").parts
    return ".".join(("eorinfer", *(parts[:-1] if parts[-1] == "__init__" else parts)))


def import_graph(root: Path) -> dict[str, dict[str, str]]:
    """The imports between modules of the same package, at any depth, under ``root``.

    Returns ``{module: {imported module: "path:line" of its first import}}``, every module of
    the tree a key. ``from pkg import name`` imports the submodule ``pkg.name`` when there is
    one, else ``pkg`` itself (its ``__init__``); ``import a.b.c`` imports ``a.b.c``. The
    implicit import of a module's parent packages is not an edge. "Same package" is the
    layer-table row (:func:`package_of`): ``design/``, ``signal/`` with its sub-packages, ...
    """
    files = {module_name(p.relative_to(root)): p.relative_to(root)
             for p in sorted(root.rglob("*.py"))}
    graph: dict[str, dict[str, str]] = {}
    for mod, rel in files.items():
        edges: dict[str, str] = {}
        for line, module, names in _raw_imports(root / rel, rel):
            subs = [f"{module}.{n}" for n in names if f"{module}.{n}" in files]
            for target in subs if names and len(subs) == len(names) else [*subs, module]:
                while target and target not in files:  # a name inside a module
                    target = target.rpartition(".")[0]
                if (target and target != mod
                        and package_of(files[target]) == package_of(rel)):
                    edges.setdefault(target, f"{rel.as_posix()}:{line}")
        graph[mod] = edges
    return graph


def strongly_connected(graph: dict[str, dict[str, str]]) -> list[tuple[str, ...]]:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[tuple[str, ...]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while not comp or comp[-1] != v:
                comp.append(stack.pop())
            if len(comp) > 1:
                found.append(tuple(sorted(comp)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def import_cycles(root: Path) -> dict[tuple[str, ...], str]:
    """Every import cycle between modules of one package: ``{modules: its imports}``."""
    graph = import_graph(root)
    return {comp: "; ".join(f"{a} -> {b} ({where})" for a in comp
                            for b, where in sorted(graph[a].items()) if b in comp)
            for comp in strongly_connected(graph)}


def long_functions(root: Path, limit: int = MAX_FUNCTION_LINES) -> list[str]:
    """``path:line name: N lines`` of every function (or method) longer than ``limit`` lines."""
    bad = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > limit:
                    bad.append(f"{path.relative_to(root).as_posix()}:{node.lineno} "
                               f"{node.name}: {n} lines (at most {limit})")
    return bad


def imports_of_own_package(root: Path, package: str) -> list[str]:
    """Imports of ``eorinfer.<package>`` (its ``__init__``) by the package's own modules."""
    init = f"eorinfer.{package}"
    return [f"{where} imports {init}" for mod, edges in import_graph(root).items()
            if mod.startswith(init + ".") for target, where in edges.items() if target == init]


def test_no_import_cycle_within_a_package():
    cycles = {c: why for c, why in import_cycles(PKG).items() if c not in CYCLES_ALLOWED}
    assert not cycles, "\n".join(cycles.values())


def test_cycle_allowances_are_still_needed():
    stale = [f"{c} ({why})" for c, why in CYCLES_ALLOWED.items() if c not in import_cycles(PKG)]
    assert not stale, "remove from CYCLES_ALLOWED: " + "; ".join(stale)


def test_no_function_is_longer_than_the_limit():
    bad = long_functions(PKG)
    assert not bad, "\n".join(bad)


def test_sampler_factory_does_not_import_the_samplers_package_back():
    """``samplers/__init__`` is a lazy front: it loads the factory on first access only."""
    assert imports_of_own_package(PKG, "samplers") == []
    code = ("import sys, eorinfer.samplers as s; lazy = 'eorinfer.samplers.factory' not in "
            "sys.modules; from eorinfer.samplers.factory import get_sampler; "
            "print(lazy, s.get_sampler is get_sampler)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "True"]


def _write(root: Path, rel: str, text: str) -> None:
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text), encoding="utf-8")


def test_checker_catches_a_deliberately_added_upward_import(tmp_path):
    """A synthetic tree: every kind of forbidden import is reported with file and line."""
    root = tmp_path / "eorinfer"
    _write(root, "__init__.py", "from eorinfer._version import __version__\n")
    _write(root, "_version.py", "__version__ = '0'\n")
    _write(root, "inference/__init__.py", "")
    _write(root, "inference/fit.py", """\
        import numpy as np
        from eorinfer.results.result import Result


        def fit():
            from eorinfer.pipeline.fit import fit as driver
            return driver
        """)
    _write(root, "beam/__init__.py", "")
    _write(root, "beam/station.py", "from ..design import products\n")
    _write(root, "samplers/__init__.py", "from eorinfer import report\n")
    _write(root, "results/__init__.py", "")
    _write(root, "newpkg/mod.py", "")
    bad = layer_violations(root)
    assert bad == [
        "beam/station.py:1 imports eorinfer.design "
        "(layer beam may not import layer design)",
        "inference/fit.py:6 imports eorinfer.pipeline.fit "
        "(layer inference may not import layer pipeline)",
        "newpkg/mod.py: package 'newpkg' is not in the layer table",
        "samplers/__init__.py:1 imports eorinfer.report "
        "(layer samplers may not import layer report)",
    ]
    # the same tree without the upward imports is clean
    _write(root, "inference/fit.py", "from eorinfer.results.result import Result\n")
    (root / "beam/station.py").write_text("from ..sky import model\n", encoding="utf-8")
    (root / "samplers/__init__.py").write_text("from eorinfer import inference\n")
    (root / "newpkg/mod.py").unlink()
    (root / "newpkg").rmdir()
    assert layer_violations(root) == []


def test_cycle_checker_catches_every_kind_of_cycle(tmp_path):
    """A synthetic tree: module-level, in-function, importlib and ``__init__`` cycles are found."""
    root = tmp_path / "eorinfer"
    _write(root, "__init__.py", "")
    _write(root, "design/__init__.py", "")
    # a pair: a module-level import one way, an in-function import the other way
    _write(root, "design/a.py", "from eorinfer.design.b import g\n")
    _write(root, "design/b.py", """\
        def g():
            from . import a
            return a
        """)
    # a trio closed by importlib with a literal name
    _write(root, "design/c.py", "import eorinfer.design.d\n")
    _write(root, "design/d.py", "from eorinfer.design import e\n")
    _write(root, "design/e.py", """\
        import importlib


        def load():
            return importlib.import_module("eorinfer.design.c")
        """)
    # a package __init__ re-exporting a module that takes a name from the __init__
    _write(root, "signal/__init__.py", "from eorinfer.signal.model import Model\n")
    _write(root, "signal/model.py", "from eorinfer.signal import UNITS\n")
    # not cycles: a submodule taken from its package, and a loop through another package
    _write(root, "signal/other.py", "from eorinfer.signal import model\n")
    _write(root, "sky/__init__.py", "")
    _write(root, "sky/x.py", "from eorinfer.beam.y import f\n")
    _write(root, "beam/__init__.py", "")
    _write(root, "beam/y.py", "from eorinfer.sky import x\n")
    cycles = import_cycles(root)
    assert list(cycles) == [
        ("eorinfer.design.a", "eorinfer.design.b"),
        ("eorinfer.design.c", "eorinfer.design.d", "eorinfer.design.e"),
        ("eorinfer.signal", "eorinfer.signal.model"),
    ]
    assert cycles[("eorinfer.design.a", "eorinfer.design.b")] == (
        "eorinfer.design.a -> eorinfer.design.b (design/a.py:1); "
        "eorinfer.design.b -> eorinfer.design.a (design/b.py:2)")
    assert "eorinfer.design.e -> eorinfer.design.c (design/e.py:5)" in cycles[
        ("eorinfer.design.c", "eorinfer.design.d", "eorinfer.design.e")]
    # breaking each cycle where it belongs leaves the tree clean
    _write(root, "design/b.py", "def g():\n    return 1\n")
    _write(root, "design/e.py", "import importlib\n")
    _write(root, "signal/units.py", "UNITS = 'K'\n")
    _write(root, "signal/model.py", "from eorinfer.signal.units import UNITS\n")
    assert import_cycles(root) == {}


def test_long_function_and_own_package_checkers_flag_a_bad_snippet(tmp_path):
    root = tmp_path / "eorinfer"
    body = "".join(f"    x{i} = {i}\n" for i in range(78))
    _write(root, "samplers/__init__.py", "")
    _write(root, "samplers/long.py",  # 80 lines (allowed), then 81 lines in a class (not)
           f"def fits():\n    \"\"\"Doc.\"\"\"\n{body}\n\nclass A:\n"
           f"    async def too_long(self):\n" + textwrap.indent(body, "    ")
           + "        return 1\n        return 2\n")
    _write(root, "samplers/factory.py", """\
        def get_sampler(name):
            from eorinfer.samplers import Sampler
            return Sampler
        """)
    _write(root, "samplers/base.py", "from eorinfer.samplers import pool\n")
    _write(root, "samplers/pool.py", "")
    assert long_functions(root) == ["samplers/long.py:84 too_long: 81 lines (at most 80)"]
    assert long_functions(root, limit=79) == [
        "samplers/long.py:1 fits: 80 lines (at most 79)",
        "samplers/long.py:84 too_long: 81 lines (at most 79)"]
    assert imports_of_own_package(root, "samplers") == [
        "samplers/factory.py:2 imports eorinfer.samplers"]


def test_table_is_acyclic_and_complete():
    """Every row names only known packages, and no two packages may import each other."""
    for src, targets in ALLOWED.items():
        assert src in LAYER
        for dst in targets:
            assert dst in LAYER, f"{src} -> unknown {dst}"
            assert src not in ALLOWED[dst], f"{src} <-> {dst}"
    on_disk = {package_of(p.relative_to(PKG)) for p in PKG.rglob("*.py")}
    assert on_disk <= set(ALLOWED), on_disk - set(ALLOWED)


def _doc_table() -> dict[str, tuple[str, str]]:
    rows = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^\| `([\w.]+)` \| (\w+) \| (.*?) \|$", line.strip())
        if m:
            rows[m.group(1)] = (m.group(2), m.group(3))
    return rows


def test_docs_show_the_same_table():
    rows = _doc_table()
    assert set(rows) == set(ALLOWED), set(rows) ^ set(ALLOWED)
    for pkg, (layer, may) in rows.items():
        assert layer == LAYER[pkg], pkg
        listed = list(re.findall(r"`([\w.]+)`", may))
        groups = re.sub(r"`[\w.]+`", "", may)
        listed += list(BASE) * ("base" in groups) + list(PHYSICS) * ("physics" in groups)
        assert sorted(listed) == sorted(ALLOWED[pkg]), (pkg, listed)


def test_third_party_imports_are_confined():
    bad = []
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG)
        for line, module in imported_modules(path, rel):
            owners = THIRD_PARTY_OWNERS.get(module.split(".")[0])
            if owners and rel.as_posix() not in owners and package_of(rel) not in owners:
                bad.append(f"{rel.as_posix()}:{line} imports {module} (only {owners})")
    assert not bad, "\n".join(bad)


def test_nothing_imports_cli():
    bad = [f"{p.relative_to(PKG)}:{line} imports {m}"
           for p in PKG.rglob("*.py") if package_of(p.relative_to(PKG)) not in ("cli", "__main__")
           for line, m in imported_modules(p, p.relative_to(PKG)) if target_package(m) == "cli"]
    assert not bad, bad


#: Modules allowed to set numpy's global generator, each with the reason.
GLOBAL_RANDOM_ALLOWED = {
    "design/pso.py": "pyswarms draws from numpy's global generator: the driver swaps in its own "
                     "seeded stream for each step and restores the caller's state",
    "samplers/ultranest.py": "UltraNest draws from numpy's global generator: the adapter sets it "
                             "from the run's seed for the run and restores the caller's state",
}


def test_no_global_numpy_random():
    offenders = []
    for path in list(PKG.rglob("*.py")):
        text = path.read_text()
        rel = str(path.relative_to(PKG))
        for bad in ("np.random.seed(", "np.random.rand(", "np.random.randn(",
                    "np.random.normal(", "np.random.uniform(", "np.random.choice(",
                    "np.random.random(", "np.random.randint(", "np.random.shuffle(",
                    "np.random.permutation(", "np.random.set_state("):
            if bad in text and rel not in GLOBAL_RANDOM_ALLOWED:
                offenders.append(f"{rel}: {bad}")
    assert not offenders, offenders
    for rel in GLOBAL_RANDOM_ALLOWED:  # an allowance that is no longer needed goes
        assert "np.random.set_state(" in (PKG / rel).read_text(), rel


def test_import_has_no_side_effects():
    code = ("import sys, eorinfer; mods = [m for m in ('matplotlib', 'emcee', 'dynesty', "
            "'arviz', 'healpy') if m in sys.modules]; print(','.join(mods))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_the_old_fit_path_is_gone():
    import eorinfer.inference as inference

    with pytest.raises(AttributeError, match="no attribute 'fit'"):
        inference.fit  # noqa: B018  (removed in 0.2.0: eorinfer.pipeline.fit.fit)
