"""The notebooks in notebooks/ run top to bottom (executed with nbclient at a reduced size: the notebooks read
EHL_JAX_NOTEBOOK_FAST=1 and shrink grids, speeds and iterations). Each starts a fresh kernel and compiles its
solvers, so together they take several minutes on a 2-core CPU: marked ``slow`` (``make test-all`` runs them).
"""

import re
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
    # the kernel picks Jupyter's inline backend itself; an inherited MPLBACKEND (e.g. Agg) would swallow the figures
    monkeypatch.delenv("MPLBACKEND", raising=False)
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=1200, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    blank = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and _draws(c.source) and not _has_image(c)]
    assert not blank, f"{path.name}: plotting cells {blank} produced no image"


#: a cell that draws: pyplot calls, the package's plotting helpers, or an IPython image
_DRAWS = re.compile(r"\bplt\.|\bplot_\w+\(|\bImage\(|\.plot\(|pcolormesh")


def _draws(source: str) -> bool:
    return bool(_DRAWS.search(source))


def _has_image(cell) -> bool:
    return any("image/png" in o.get("data", {}) for o in cell.get("outputs", [])
               if o.output_type in ("display_data", "execute_result"))


def test_plot_cells_are_recognised():
    """The image check above looks at the right cells: every notebook has cells that draw, and no drawing
    cell calls matplotlib.use (a non-interactive backend there would leave the cell without an image)."""
    import nbformat

    for p in NOTEBOOKS:
        cells = [c for c in nbformat.read(p, as_version=4).cells if c.cell_type == "code"]
        assert any(_draws(c.source) for c in cells), p.name
        assert not any("matplotlib.use(" in c.source for c in cells), p.name
