"""The notebooks execute (short runs: GYROWAVE_QUICK=1) and are stored without outputs."""

import os
from pathlib import Path

import nbformat
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
ROOT = Path(__file__).resolve().parents[1]


def _execute(path: Path) -> nbformat.NotebookNode:
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    # the suite's compilation cache (GYROWAVE_CACHE_DIR, tests/conftest.py) is inherited
    env = {"GYROWAVE_QUICK": "1",
           # the kernel imports this checkout's gyrowave, not an installed copy
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        NotebookClient(nb, timeout=900, kernel_name="python3",
                       resources={"metadata": {"path": str(path.parent)}}).execute()
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return nb


def test_three_notebooks_stored_without_outputs():
    assert [p.name for p in NOTEBOOKS] == ["01-quickstart.ipynb", "02-paper-reproduction.ipynb",
                                           "03-design-study.ipynb"]
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None, path.name


def test_quickstart_executes():
    nb = _execute(NOTEBOOKS[0])
    last = nb.cells[-1]
    assert any("image/png" in o.get("data", {}) for o in last.outputs)  # the figure drawn


@pytest.mark.slow
@pytest.mark.parametrize("name, figures", [("02-paper-reproduction.ipynb", 10),
                                           ("03-design-study.ipynb", 2)])
def test_notebook_executes(name, figures):
    nb = _execute(next(p for p in NOTEBOOKS if p.name == name))
    images = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code"
                 for o in c.outputs)
    assert images == figures  # every figure cell drew its figure, once
