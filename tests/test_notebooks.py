"""The tutorial notebooks: the expected path, stored with their outputs, and each one runs.

The notebooks are stored *with* their outputs (the documentation site renders them and a
reader on GitHub sees the plots), so the cheap tests check what is stored — every code cell
executed in order, no error, a figure, prose — and the slow test executes each notebook on
short durations (``TRUCK_NOTEBOOK_QUICK=1``) to show that it still runs against the code.
"""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

FOLDER = Path(__file__).parent.parent / "notebooks"

#: The tutorial path, in the order a user learns it (the documentation's navigation names
#: these files), and the numerics section.
EXPECTED = [
    "01_truck_and_modes.ipynb",
    "02_first_controller_lqr.ipynb",
    "03_realistic_loop.ipynb",
    "04_preview_and_mpc.ipynb",
    "05_own_controller.ipynb",
    "06_studies.ipynb",
    "07_robustness_and_tuning.ipynb",
    "08_exports.ipynb",
    "numerics/dae_formulations.ipynb",
]
NOTEBOOKS = [FOLDER / name for name in EXPECTED]


def _code_cells(nb):
    return [cell for cell in nb.cells if cell.cell_type == "code"]


def _outputs(nb):
    return [out for cell in _code_cells(nb) for out in cell.outputs]


def _images(nb) -> int:
    return sum("image/png" in out.get("data", {}) for out in _outputs(nb))


def _texts(out) -> list[str]:
    """Every text an output holds: a stream, an error's traceback, each text-like datum."""
    if out.output_type == "stream":
        return [out.text]
    if out.output_type == "error":
        return [out.ename, out.evalue, *out.traceback]
    return [
        v
        for k, v in out.get("data", {}).items()
        if isinstance(v, str) and not k.startswith("image/")
    ]


def test_the_notebooks_are_the_tutorial_path():
    found = sorted(
        str(p.relative_to(FOLDER)) for p in FOLDER.rglob("*.ipynb") if "_output" not in p.parts
    )
    assert found == sorted(EXPECTED)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_stored_with_its_outputs(path):
    nb = nbformat.read(path, as_version=4)
    cells = _code_cells(nb)
    counts = [cell.execution_count for cell in cells]
    assert counts == list(range(1, len(cells) + 1)), f"{path.name}: not run top to bottom once"
    errors = [out for out in _outputs(nb) if out.output_type == "error"]
    assert not errors, f"{path.name} stores an error: {errors[0].ename}: {errors[0].evalue}"
    assert _images(nb) >= 1, f"{path.name} stores no figure"
    markdown = sum(cell.cell_type == "markdown" for cell in nb.cells)
    assert markdown >= len(cells), (
        f"{path.name}: {markdown} Markdown cells for {len(cells)} code cells"
    )
    title = nb.cells[0].source
    assert nb.cells[0].cell_type == "markdown" and title.startswith("# ") and title[2] != "#"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_outputs_are_not_stale(path):
    # the cheap sense: the kernel is the suite's python3 and no output is a traceback or a warning
    nb = nbformat.read(path, as_version=4)
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3", path.name
    for cell in _code_cells(nb):
        for out in cell.outputs:
            for text in _texts(out):
                for word in ("Traceback", "Warning"):
                    assert word not in text, (
                        f"{path.name}, cell [{cell.execution_count}]: {text[:300]}"
                    )


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes(path, tmp_path, monkeypatch):
    monkeypatch.setenv("TRUCK_NOTEBOOK_QUICK", "1")
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(path, as_version=4)
    # in a fresh folder: the files a notebook writes (its _output/) go there, not into the tree
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    errors = [out for out in _outputs(nb) if out.output_type == "error"]
    assert not errors, f"{path.name}: {errors[0].ename}: {errors[0].evalue}"
    assert _images(nb) >= 1, f"{path.name} shows no plot"
    shown = [t for out in _outputs(nb) for t in _texts(out)]
    assert not [t for t in shown if "Warning" in t or "Traceback" in t], (
        f"{path.name} printed a warning"
    )
