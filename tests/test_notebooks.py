"""The notebooks in notebooks/ run top to bottom (executed with nbclient at a reduced size: the notebooks read
EHL_JAX_NOTEBOOK_FAST=1 and shrink grids, speeds and iterations). Each starts a fresh kernel and compiles its
solvers, so together they take several minutes on a 2-core CPU: marked ``slow`` (``make test-all`` runs them).
"""

from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))


def test_notebooks_exist_and_have_no_outputs():
    names = [p.stem for p in NOTEBOOKS]
    for n in ("01_tables_and_stribeck", "02_transient_paper_cases", "03_fit_rig_data", "04_seal_design",
              "05_design_map"):
        assert n in names
    import nbformat

    for p in NOTEBOOKS:
        nb = nbformat.read(p, as_version=4)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert not cell.get("outputs") and cell.get("execution_count") is None, f"{p.name} has outputs"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("EHL_JAX_NOTEBOOK_FAST", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=1200, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
