"""How an error names what was given: the command line's flags inside ``gyrowave ...``, the
Python API's keyword arguments everywhere else.

The messages are written once, in the command line's words (``--tune pto.damping=10:0.1:
LOW must be < HIGH``); a public function decorated with :func:`python_names` re-words the
:class:`~gyrowave.config.ConfigError` it raises when called from Python
(``tune['pto.damping'] = (10, 0.1): low must be < high``). The CLI runs its commands
inside :func:`command_line`, where messages keep their flags.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import re

from .config import ConfigError

_CALLER = contextvars.ContextVar("gyrowave_caller", default="python")

# (pattern, replacement) in order; a flag's argument becomes the keyword's value
_RULES = [
    (re.compile(r"--tune KEY=LOW:HIGH"), "tune={KEY: (LOW, HIGH)}"),
    (re.compile(r"--tune ([\w.]+)=([-+\w.]+?):([-+\w.]+?)(?=[:;,]?(\s|$|\)))"),
     lambda m: f"tune[{m.group(1)!r}] = ({m.group(2)}, {m.group(3)})"),
    (re.compile(r"--tune ('[^']*')"), r"the tune item \1"),
    (re.compile(r"--tune ([\w.]+)"), lambda m: f"tune[{m.group(1)!r}]"),
    (re.compile(r"LOW must be < HIGH"), "low must be < high"),
    (re.compile(r"LOW and HIGH must"), "low and high must"),
    (re.compile(r"--limit ('[^']*')"), r"the limits item \1"),
    (re.compile(r"--limit ([\w.]+)"), r"limits (\1)"),
    (re.compile(r"--from CUBE\.h5"), "source=CUBE.h5"),
    (re.compile(r"--from (\S+?)(?=:?(\s|$))"), r"source=\1"),
    (re.compile(r"--per ([\w.]+)"), lambda m: f"per={m.group(1)!r}"),
    (re.compile(r"--objective ('[^']*')"), r"objective=\1"),
    (re.compile(r"--set ([\w.]+)=(\S+)"), lambda m: f"overrides={{{m.group(1)!r}: {m.group(2)}}}"),
    (re.compile(r"--(overwrite|resume)\b"), r"\1=True"),
    (re.compile(r"--out (\S+?)(?=[:;,]?(\s|$))"), lambda m: f"out={m.group(1)!r}"),
    (re.compile(r"(?<![\w-])--([a-z][a-z_]*)"), r"\1="),
]


def pythonise(message: str) -> str:
    """A CLI-worded message in the Python API's words (keyword arguments, not flags)."""
    for pattern, repl in _RULES:
        message = pattern.sub(repl, message)
    return message


@contextlib.contextmanager
def command_line():
    """Inside: errors keep the command line's flags (the CLI runs its commands here)."""
    token = _CALLER.set("cli")
    try:
        yield
    finally:
        _CALLER.reset(token)


def python_names(fn):
    """Decorate a public function: its ConfigError, raised to a Python caller, names the
    keyword arguments instead of the CLI's flags (same exception class)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if _CALLER.get() == "cli":
            return fn(*args, **kwargs)
        try:
            return fn(*args, **kwargs)
        except ConfigError as e:
            text = pythonise(str(e))
            if text == str(e):
                raise
            raise type(e)(text) from None
    return wrapper
