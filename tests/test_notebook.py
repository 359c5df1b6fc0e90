"""The tutorial notebook runs headless, top to bottom, in its short mode; the committed copy
keeps the outputs of a full run, small and without machine paths."""

from pathlib import Path
import re
import sys

from ipykernel.kernelspec import write_kernel_spec
from jupyter_client.kernelspec import KernelSpecManager
from nbclient import NotebookClient
import nbformat
import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "dct_tracking.ipynb"
SUMMARY = re.compile(r"^mixed_disturbance \[dct, seed 0\]: (SUCCESS|FAILURE), ", re.MULTILINE)


def _text(outputs):
    parts = []
    for output in outputs:
        if output.output_type == "stream":
            parts.append(output.text)
        elif output.output_type in ("execute_result", "display_data"):
            parts.append(output.get("data", {}).get("text/plain", ""))
    return "".join(parts)


MACHINE_PATH = re.compile(r"(?<![\w.])/(?:home|work|tmp|root|Users|mnt|opt|var)/")


def test_saved_with_small_outputs_and_no_machine_path():
    # The site renders the committed outputs (mkdocs.yml: execute: false), so they are those
    # of one full run: `jupyter nbconvert --to notebook --execute --inplace` in notebooks/.
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code_cells = [cell for cell in nb.cells if cell.cell_type == "code"]
    images = [o for cell in code_cells for o in cell.outputs if "image/png" in o.get("data", {})]
    assert len(images) == 4
    assert not [o for cell in code_cells for o in cell.outputs if o.output_type == "error"]
    assert NOTEBOOK.stat().st_size < 1_000_000
    for cell in code_cells:
        for output in cell.outputs:
            image = output.get("data", {}).get("image/png", "")
            assert len(image) < 300_000, cell.source[:80]
        assert not MACHINE_PATH.search(_text(cell.outputs)), cell.source[:80]


@pytest.mark.closed_loop  # the notebook runs trials (its kernel; nothing here names them)
def test_notebook_executes_in_short_mode(tmp_path, monkeypatch):
    # A kernel spec for this very interpreter, found first on JUPYTER_PATH, so that a
    # "python3" kernel installed elsewhere (user or system) cannot shadow it.
    write_kernel_spec(tmp_path / "kernels" / "python3")
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path))
    monkeypatch.setenv("DCT_NOTEBOOK_SHORT", "1")
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = NotebookClient(
        nb,
        timeout=300,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK.parent)}},
    )
    assert KernelSpecManager().get_kernel_spec("python3").argv[0] == sys.executable
    client.execute()  # Raises CellExecutionError, naming the cell, if any cell fails.

    errors = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs
              if o.output_type == "error"]
    assert errors == []
    text = "\n".join(_text(cell.outputs) for cell in nb.cells if cell.cell_type == "code")
    assert "short mode: 2 s trial" in text
    assert "simulated 2.0 s in" in text
    assert SUMMARY.search(text), text[-2000:]
    assert "verification passed" in text
    figures = sum(
        "image/png" in output.get("data", {})
        for cell in nb.cells if cell.cell_type == "code" for output in cell.outputs
    )
    assert figures == 4
