"""The progress bars of sweeps (cells done, cells/s and ETA) and of the tuner (iterations).

Where the bar goes (:func:`bar_kind`):

- in a Jupyter notebook (an IPython kernel): tqdm's widget (``tqdm.notebook``, which needs
  ``ipywidgets``: ``pip install 'gyrowave[notebook]'``); without ipywidgets, the text bar in
  the cell's output (its stderr stream) instead, with one note saying how to get the widget;
- on a terminal (``stream``, default stderr, is a tty): tqdm's text bar;
- in a pipe or a log: nothing, unless asked: ``enabled=True`` (``progress=True`` of
  :func:`gyrowave.sweep`, :func:`gyrowave.tune`, ...) or the environment variable
  ``GYROWAVE_PROGRESS=1`` draws the text bar there too. ``enabled=False`` (``--quiet``) or
  ``GYROWAVE_PROGRESS=0`` draws none anywhere.
"""

from __future__ import annotations

import os
import sys

ENV = "GYROWAVE_PROGRESS"  # "1"/"on"/"true": a bar even in a pipe; "0"/"off"/"false": none
_ON, _OFF = ("1", "on", "true", "yes"), ("0", "off", "false", "no")
WIDGET_NOTE = ("gyrowave: the progress widget needs ipywidgets (pip install ipywidgets, or "
               "'gyrowave[notebook]'); showing a text bar instead")
_noted = []


def in_notebook() -> bool:
    """True inside a Jupyter kernel (IPython's ZMQ shell), as tqdm.autonotebook decides."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    try:
        shell = ipython.get_ipython()
    except Exception:  # an IPython that cannot say
        return False
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def widgets_available() -> bool:
    """Whether ipywidgets imports (tqdm's notebook bar needs it)."""
    try:
        import ipywidgets  # noqa: F401
    except ImportError:
        return False
    return True


def bar_kind(enabled: bool | None = None, stream=None) -> str | None:
    """"widget", "text" or None (no bar) for ``enabled`` (None: decide) and ``stream``."""
    env = os.environ.get(ENV, "").strip().lower()
    if enabled is False or (enabled is None and env in _OFF):
        return None
    if in_notebook() and (stream is None or stream is sys.stderr):
        return "widget" if widgets_available() else "text"
    if enabled or env in _ON:
        return "text"
    stream = stream or sys.stderr
    return "text" if getattr(stream, "isatty", lambda: False)() else None


class Progress:
    """``update(n)`` after each finished chunk; ``close()`` at the end.

    ``total`` cells in all, ``done`` of them already finished (a resumed sweep), ``label``
    the unit shown ("cells"). ``enabled``: None decides by where it runs (module doc).
    """

    def __init__(self, total: int, done: int = 0, *, enabled: bool | None = None,
                 stream=None, label: str = "cells", desc: str | None = None):
        self.kind = bar_kind(enabled, stream)
        self.stream = stream or sys.stderr
        self.enabled = self.kind is not None
        self.total, self.done, self.label = total, done, label
        self._bar = None
        # the rate counts only cells computed now, not the resumed ones (initial)
        kw = dict(total=total, initial=done, unit=f" {label}", desc=desc, smoothing=0.3,
                  leave=True)
        if self.kind == "widget":
            from tqdm.notebook import tqdm

            self._bar = tqdm(**kw)
        elif self.kind == "text":
            from tqdm.std import tqdm

            if in_notebook() and not _noted:
                _noted.append(True)
                print(WIDGET_NOTE, file=self.stream)
            self._bar = tqdm(file=self.stream, dynamic_ncols=True, **kw)

    def update(self, n: int) -> None:
        """Advance the count by ``n`` (and the bar, if one is shown)."""
        self.done += n
        if self._bar is not None:
            self._bar.update(n)

    def note(self, text: str) -> None:
        """Show ``text`` beside the bar (tqdm's postfix), e.g. the lanes still active."""
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def close(self, finished: bool = False) -> None:
        """Close the bar; ``finished``: it ended early but is complete (the tuner's
        iterations stop before their maximum), so the bar ends at 100 %."""
        if self._bar is not None:
            if finished and self.done < self.total:
                self._bar.total = self.done
                self._bar.refresh()
            self._bar.close()
            self._bar = None


def tuning_progress(progress, total: int, lanes: int):
    """The tuner's per-iteration hook for ``progress`` of :func:`gyrowave.tune`: a callable
    is the hook itself (called as ``progress(iteration, lanes_active, aux)``); None or a
    bool draws a bar of iterations (at most ``total``) with the lanes still active, as
    :class:`Progress` decides. Returns ``(hook, close)``."""
    if callable(progress):
        return progress, lambda: None
    bar = Progress(total, enabled=progress, label="iterations", desc="tune")

    def hook(iteration, active, aux=None):
        bar.update(iteration - bar.done)
        bar.note(f"{active} of {lanes} lanes active")

    return (hook if bar.enabled else None), (lambda: bar.close(finished=True))
