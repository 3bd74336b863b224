"""Physics layers never import inference layers; nothing imports the CLI."""

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "eorinfer"
PHYSICS = {"sky", "beam", "drift", "design", "signal", "foreground", "geometry"}
INFERENCE = {"inference", "samplers", "results", "report", "pipeline", "cli"}


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def _layer(path: Path) -> str:
    rel = path.relative_to(PKG)
    return rel.parts[0].removesuffix(".py")


def test_physics_does_not_import_inference():
    bad = []
    for path in PKG.rglob("*.py"):
        if _layer(path) not in PHYSICS:
            continue
        for mod in _imports(path):
            parts = mod.split(".")
            if parts[0] == "eorinfer" and len(parts) > 1 and parts[1] in INFERENCE:
                bad.append(f"{path.relative_to(PKG)} imports {mod}")
            if parts[0] in ("matplotlib", "emcee", "dynesty", "arviz", "corner"):
                bad.append(f"{path.relative_to(PKG)} imports {mod}")
    assert not bad, "\n".join(bad)


def test_nothing_imports_cli():
    bad = [f"{p.relative_to(PKG)}" for p in PKG.rglob("*.py") if _layer(p) != "cli"
           and _layer(p) != "__main__"
           and any(m.startswith("eorinfer.cli") for m in _imports(p))]
    assert not bad, bad


def test_sampler_imports_are_confined():
    owners = {"emcee": "samplers/emcee.py", "dynesty": "samplers/dynesty.py"}
    for path in PKG.rglob("*.py"):
        for mod in _imports(path):
            top = mod.split(".")[0]
            if top in owners:
                assert str(path.relative_to(PKG)) == owners[top], f"{path} imports {mod}"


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
    import subprocess
    import sys

    code = ("import sys, eorinfer; mods = [m for m in ('matplotlib', 'emcee', 'dynesty', "
            "'arviz', 'healpy') if m in sys.modules]; print(','.join(mods))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
