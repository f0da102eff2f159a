"""Old module paths that still import: each is the module at its new home, with a warning.

The package was flat; its modules now live in rooms (``physics/``, ``solvers/``, ``study/``,
``tuning/``). A script that imports ``gyrowave.model`` gets ``gyrowave.physics.model`` itself
(the same module object, so ``monkeypatch`` and ``isinstance`` keep working) and one
``DeprecationWarning`` naming the new path. One table, one finder; no shim files.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

# old dotted path -> new dotted path
MOVED: dict[str, str] = {
    "gyrowave.grid": "gyrowave.study.grid",
    "gyrowave.sweeper": "gyrowave.study.sweeper",
    "gyrowave.cube": "gyrowave.study.cube",
    "gyrowave.run": "gyrowave.study.run",
}


class _Finder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, fullname, path=None, target=None):
        if fullname in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        new = MOVED[spec.name]
        warnings.warn(f"{spec.name} moved to {new}; import it from there", DeprecationWarning,
                      stacklevel=4)
        return importlib.import_module(new)

    def exec_module(self, module):  # the new module is already executed
        pass


def install() -> None:
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
