"""The progress bar (tqdm.auto): cells done, cells/s and ETA on a terminal; silent otherwise."""

import io
import re

from gyrowave.progress import Progress


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_bar_on_a_terminal_shows_done_rate_and_eta():
    stream = _Tty()
    bar = Progress(100, 20, stream=stream)  # 20 cells already done (a resumed sweep)
    bar.update(30)
    bar.close()
    last = stream.getvalue().rstrip("\n").split("\r")[-1]
    assert "50/100" in last and "cells/s" in last
    # tqdm's "[elapsed<remaining" field: the ETA is a clock once a rate is known
    assert re.search(r"<\d+:\d\d", last), last
    assert bar.done == 50


def test_silent_when_not_a_terminal_or_disabled():
    plain = io.StringIO()
    bar = Progress(10, stream=plain)
    bar.update(10)
    bar.close()
    assert plain.getvalue() == "" and bar.done == 10
    quiet = _Tty()
    Progress(10, stream=quiet, enabled=False).update(5)
    assert quiet.getvalue() == ""


def test_enabled_overrides_a_plain_stream():
    plain = io.StringIO()
    bar = Progress(4, stream=plain, enabled=True)
    bar.update(4)
    bar.close()
    assert "4/4" in plain.getvalue()


# --- where the bar goes (issue 16, point 2) ------------------------------------------------

import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from gyrowave import progress as progress_mod  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
WIDGET = "application/vnd.jupyter.widget-view+json"


@pytest.fixture(autouse=True)
def _no_env(monkeypatch):
    monkeypatch.delenv(progress_mod.ENV, raising=False)


def test_the_environment_variable_asks_for_a_bar_or_for_none(monkeypatch):
    monkeypatch.setenv(progress_mod.ENV, "1")
    plain = io.StringIO()
    bar = Progress(3, stream=plain)
    bar.update(3)
    bar.close()
    assert "3/3" in plain.getvalue()
    monkeypatch.setenv(progress_mod.ENV, "0")
    tty = _Tty()
    Progress(3, stream=tty).update(3)
    assert tty.getvalue() == ""
    # an explicit argument wins over the variable
    monkeypatch.setenv(progress_mod.ENV, "off")
    assert Progress(3, stream=_Tty(), enabled=True).enabled


def _bar_in_a_process(env_value=None) -> str:
    """stderr of a real process whose stderr is a pipe, drawing a 10-cell bar."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop(progress_mod.ENV, None)
    if env_value is not None:
        env[progress_mod.ENV] = env_value
    code = ("from gyrowave.progress import Progress\n"
            "b = Progress(10)\nfor _ in range(10): b.update(1)\nb.close()\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=120, check=True)
    return r.stderr


def test_a_pipe_shows_nothing_unless_asked():
    assert _bar_in_a_process() == ""
    assert "10/10" in _bar_in_a_process("1")


def test_the_tuner_hook_draws_iterations_and_lanes(capsys):
    hook, close = progress_mod.tuning_progress(True, total=50, lanes=6)
    for it, active in ((1, 6), (2, 4), (3, 0)):
        hook(it, active, {})
    close()
    err = capsys.readouterr().err
    # stopped at iteration 3 of at most 50: the bar ends complete, at 3/3
    assert "3/3" in err and "0 of 6 lanes active" in err and "iterations" in err
    calls = []
    hook, close = progress_mod.tuning_progress(lambda *a: calls.append(a), 50, 6)
    hook(1, 6, None)
    close()
    assert calls == [(1, 6, None)]  # a callable is the hook itself
    assert progress_mod.tuning_progress(False, 50, 6)[0] is None


def test_a_notebook_sweep_shows_the_widget_or_the_documented_text_bar(tmp_path):
    """Execute a notebook whose cells sweep 2 cells: with ipywidgets the output holds a
    widget; with ipywidgets hidden, the note and a text bar on the cell's stderr."""
    import nbformat
    from nbclient import NotebookClient

    sweep = ('ds = gyrowave.sweep(axes={"wave.omega": [4.0, 4.76]}, '
             'overrides={"simulation.duration": 20.0, "simulation.average_from": 10.0, '
             '"simulation.ramp": 5.0})\nprint(int((ds.status == 0).sum()))')
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("import gyrowave"),
                nbformat.v4.new_code_cell(sweep),
                nbformat.v4.new_code_cell("import sys\nsys.modules['ipywidgets'] = None\n"
                                          + sweep)]
    env = {progress_mod.ENV: "",  # the suite's compilation cache is inherited
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        NotebookClient(nb, timeout=600, kernel_name="python3",
                       resources={"metadata": {"path": str(tmp_path)}}).execute()
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    with_widgets, without = nb.cells[1].outputs, nb.cells[2].outputs
    assert any(WIDGET in o.get("data", {}) for o in with_widgets), with_widgets
    assert any(o.get("text", "").strip() == "2" for o in with_widgets)  # both cells ok
    err = "".join(o.get("text", "") for o in without if o.get("name") == "stderr")
    assert not any(WIDGET in o.get("data", {}) for o in without)
    assert progress_mod.WIDGET_NOTE in err and "2/2" in err and "cells" in err


def test_the_demo_announces_its_phases_where_a_bar_would_show(monkeypatch, capsys):
    from gyrowave import demo

    demo._phase(None, 0)  # a pipe (pytest's capture): nothing
    demo._phase(False, 1)  # --quiet: nothing
    assert capsys.readouterr().err == ""
    demo._phase(True, 0)
    monkeypatch.setenv(progress_mod.ENV, "1")
    demo._phase(None, 4)
    err = capsys.readouterr().err.splitlines()
    assert err == [f"gyrowave demo: phase 1 of 5: {demo.PHASES[0]}",
                   f"gyrowave demo: phase 5 of 5: {demo.PHASES[4]}"]
