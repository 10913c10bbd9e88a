"""The notebooks in ``notebooks/`` run top to bottom, and are committed clean.

Each notebook is executed with nbclient on the ``python3`` kernel, in a temporary working directory (a
notebook that writes files writes them there, never into the repository). A cell that raises makes
nbclient raise ``CellExecutionError``, which fails the test with the cell's traceback. Execution is
marked ``notebook`` (deselect with ``-m "not notebook"``); the cleanliness checks (no outputs, python3
kernelspec, imports limited to the package, numpy, matplotlib, IPython and the standard library) are fast
and always run.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
#: Per-cell timeout [s].
CELL_TIMEOUT = 300
#: Top-level modules a notebook may import besides the standard library.
ALLOWED_IMPORTS = {"irb120_adapt", "numpy", "matplotlib", "IPython"}


def _ids(paths: list[Path]) -> list[str]:
    return [p.stem for p in paths]


def _imported_modules(source: str) -> set[str]:
    """Top-level module names imported by a code cell (IPython magics and shell lines are skipped)."""
    lines = [ln for ln in source.splitlines() if not ln.lstrip().startswith(("%", "!"))]
    tree = ast.parse("\n".join(lines))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


def execute_notebook(path: Path, cwd: Path, timeout: int = CELL_TIMEOUT):
    """Run every cell of the notebook at ``path`` with ``cwd`` as the working directory.

    Returns the executed notebook; raises ``nbclient.exceptions.CellExecutionError`` at the first failing cell.
    """
    import nbclient

    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        kernel_name="python3",
        timeout=timeout,
        startup_timeout=120,
        resources={"metadata": {"path": str(cwd)}},
    )
    client.execute()
    return nb


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 5, f"expected the five notebooks in {NOTEBOOK_DIR}, found {[p.name for p in NOTEBOOKS]}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_is_committed_clean(path: Path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3"
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, "a notebook without code cells"
    dirty = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and (c.outputs or c.execution_count)]
    assert not dirty, f"cells {dirty} carry outputs or execution counts: clear them before committing"
    stdlib = set(sys.stdlib_module_names)
    imported = set().union(*(_imported_modules(c.source) for c in code))
    foreign = sorted(m for m in imported if m not in ALLOWED_IMPORTS and m not in stdlib)
    assert not foreign, f"imports outside irb120_adapt, numpy, matplotlib, IPython and the standard library: {foreign}"


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_runs(path: Path, tmp_path: Path):
    pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    before = sorted(p.name for p in NOTEBOOK_DIR.iterdir())
    nb = execute_notebook(path, tmp_path)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    assert sorted(p.name for p in NOTEBOOK_DIR.iterdir()) == before, "the notebook wrote into notebooks/"
