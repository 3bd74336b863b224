"""The notebooks run headlessly (small settings); those of STORED carry the outputs of a full
run, stamped with the eorinfer version that made them, the others are stripped in git."""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NB_DIR = Path(__file__).resolve().parents[2] / "notebooks"
NOTEBOOKS = ("01_array_design.ipynb", "02_inference.ipynb", "03_model_comparison.ipynb",
             "04_measured_data.ipynb")
#: committed with the outputs of a full run, and the figures each must show
STORED = {"01_array_design.ipynb": 5, "02_inference.ipynb": 2, "03_model_comparison.ipynb": 2,
          "04_measured_data.ipynb": 4}


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_is_stripped_and_only_calls_eorinfer(name):
    nb = nbformat.read(NB_DIR / name, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    if name in STORED:
        assert code and all(c.execution_count is not None for c in code)
    else:
        assert code and all(not c.outputs and c.execution_count is None for c in code)
    # no logic defined in the notebooks: no functions or classes of their own
    assert not any(line.lstrip().startswith(("def ", "class ")) for c in code
                   for line in c.source.splitlines())


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_executes(name, tmp_path, monkeypatch):
    monkeypatch.setenv("EORINFER_NB_SMALL", "1")
    monkeypatch.setenv("EORINFER_NB_OUT", str(tmp_path))
    nb = nbformat.read(NB_DIR / name, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors


@pytest.mark.parametrize("name", sorted(STORED))
def test_stored_outputs_come_from_the_current_version_and_the_full_settings(name):
    import eorinfer

    nb = nbformat.read(NB_DIR / name, as_version=4)
    assert nb.metadata.get("eorinfer_version") == eorinfer.__version__, (
        f"{name} was executed with eorinfer {nb.metadata.get('eorinfer_version')}; rerun "
        "python notebooks/make_notebooks.py --execute")
    first = next(c for c in nb.cells if c.cell_type == "code")
    text = "".join(o.get("text", "") for o in first.outputs)
    assert f"eorinfer {eorinfer.__version__}" in text and "small settings: False" in text
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if "image/png" in o.get("data", {})]
    assert len(images) >= STORED[name]
