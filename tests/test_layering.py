"""The layer table of docs/architecture.md, enforced on every import of the package.

``ALLOWED`` below is the one copy of the table in code: every package (a folder or a top-level
module of ``eorinfer/``) may import only itself and the packages listed for it. Imports inside
functions and under ``TYPE_CHECKING`` count like module-level ones. The docs show the same
table (checked by :func:`test_docs_show_the_same_table`).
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
#: import fails the test, so the list only shrinks (the lead empties it after merging #10)
TEMPORARY_ALLOWED: dict[tuple[str, str], str] = {}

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


def imported_modules(path: Path, rel: Path) -> Iterator[tuple[int, str]]:
    """``(line, absolute module name)`` of every import in a file, at any depth."""
    here = ["eorinfer", *rel.parts[:-1]]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(here[:len(here) - node.level + 1])
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            if module == "eorinfer":  # ``from eorinfer import x``: x may be a package
                for alias in node.names:
                    yield node.lineno, f"eorinfer.{alias.name}"
            else:
                yield node.lineno, module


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


def test_no_global_numpy_random():
    offenders = []
    for path in list(PKG.rglob("*.py")):
        text = path.read_text()
        for bad in ("np.random.seed(", "np.random.rand(", "np.random.randn(",
                    "np.random.normal(", "np.random.uniform(", "np.random.choice(",
                    "np.random.random(", "np.random.randint(", "np.random.shuffle(",
                    "np.random.permutation("):
            if bad in text:
                offenders.append(f"{path.relative_to(PKG)}: {bad}")
    assert not offenders, offenders


def test_import_has_no_side_effects():
    code = ("import sys, eorinfer; mods = [m for m in ('matplotlib', 'emcee', 'dynesty', "
            "'arviz', 'healpy') if m in sys.modules]; print(','.join(mods))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_old_fit_path_warns_and_is_the_pipeline_driver():
    import eorinfer.inference as inference
    from eorinfer.pipeline.fit import fit

    with pytest.warns(DeprecationWarning, match="eorinfer.pipeline.fit"):
        old = inference.fit
    assert old is fit
