"""Every fenced ```python block of README.md and docs/*.md runs, so that no example rots.

How a page's blocks are run (the convention):

* The blocks of one page run in order, in one namespace and one temporary folder, as a
  reader pastes them into one session; the folder holds first what they read and what the
  page's shell commands would have written: ``configs/`` (a copy of the repository's),
  ``cube.h5`` (the suite's shared small cube, ``cube3`` of tests/conftest.py: ω × B_g ×
  spin 20 000, 40 000 rpm, short runs) and ``run.h5`` (a run of the defaults).
* Sweeps and tunes run short: ``gyrowave.sweep`` and ``gyrowave.tune`` get the suite's
  short-run overrides (tests/conftest.py ``SHORT_RUN``: 20 s, statistics from 10 s) beneath
  the block's own, and the tuner 2 iterations from 1 start. ``gyrowave.simulate`` runs as
  written (one lane; a block may read its last seconds).
* A block may carry a marker comment ``# suite: OPTION[, OPTION]`` (on any line):
  ``small`` caps every sweep axis at 3 values (the first three of a list, ``num`` <= 3),
  ``skip`` leaves the block out (say why on the same line). A marker is for what the suite
  cannot afford; a block without one runs as written, apart from the short runs above.
* The figures a block draws are closed after it (matplotlib's Agg backend).
"""

import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ["README.md", *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```python[^\n]*\n(.*?)^```", re.S | re.M)
MARKER = re.compile(r"#\s*suite:\s*([a-z, ]+)")


def blocks(page: str) -> list[tuple[int, str]]:
    """The ```python blocks of ``page`` as (line number, source)."""
    text = (ROOT / page).read_text()
    return [(text.count("\n", 0, m.start()) + 1, m.group(1)) for m in FENCE.finditer(text)]


def _options(source: str) -> set[str]:
    found = MARKER.search(source)
    return {o.strip() for o in found.group(1).split(",")} if found else set()


def test_the_pages_have_python_blocks():
    """The extraction finds the blocks (a test that ran nothing would pass)."""
    found = {page: len(blocks(page)) for page in PAGES}
    assert found["README.md"] >= 2 and found["docs/user-guide.md"] >= 3, found
    assert _options("x = 1  # suite: small, skip (why)\n") == {"small", "skip"}


def _small_axes(axes):
    out = {}
    for k, v in (axes or {}).items():
        if isinstance(v, dict) and "num" in v:
            v = {**v, "num": min(int(v["num"]), 3)}
        elif isinstance(v, list | tuple):
            v = list(v)[:3]
        out[k] = v
    return out


def _short_entry_points(monkeypatch, small: bool):
    from conftest import SHORT_RUN

    import gyrowave

    sweep, tune = gyrowave.sweep, gyrowave.tune

    def merged(overrides):
        if overrides is None:
            return dict(SHORT_RUN)
        if isinstance(overrides, dict):
            return {**SHORT_RUN, **overrides}
        return [f"{k}={v}" for k, v in SHORT_RUN.items()] + list(overrides)

    def short_sweep(config=None, axes=None, out=None, overrides=None, **settings):
        settings.setdefault("progress", False)
        return sweep(config, _small_axes(axes) if small and axes is not None else axes, out,
                     merged(overrides), **settings)

    def short_tune(config=None, overrides=None, **kw):
        kw["settings"] = {"iterations": 2, "starts": 1, **(kw.get("settings") or {})}
        return tune(config, merged(overrides), **kw)

    monkeypatch.setattr(gyrowave, "sweep", short_sweep)
    monkeypatch.setattr(gyrowave, "tune", short_tune)


@pytest.mark.parametrize("page", [p for p in PAGES if blocks(p)])
def test_python_blocks_run(page, tmp_path, monkeypatch, cube3):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import gyrowave

    shutil.copytree(ROOT / "configs", tmp_path / "configs")
    shutil.copy(cube3, tmp_path / "cube.h5")
    gyrowave.simulate().to_hdf5(tmp_path / "run.h5")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__doc_example__"}
    ran = 0
    for line, source in blocks(page):
        options = _options(source)
        if "skip" in options:
            continue
        with monkeypatch.context() as m:
            _short_entry_points(m, "small" in options)
            try:
                exec(compile(source, f"{page}:{line}", "exec"), namespace)
            except Exception as e:  # name the block: the traceback's file is page:line
                raise AssertionError(f"{page}, the python block at line {line} fails: "
                                     f"{type(e).__name__}: {e}") from e
            finally:
                plt.close("all")
        ran += 1
    assert ran, page
