"""Stored programs: a warm process skips tracing and lowering as well as XLA's compilation.

JAX's persistent compilation cache (:mod:`gyrowave.compile_cache`) keeps what XLA compiled,
but every process still traces and lowers the solve before it can look there (about 1 s
for the sweep program, 2026-12-18). Here a compiled function's program is exported once
(:func:`jax.export.export`: the StableHLO module JAX lowered) and written to
``<cache directory>/programs/``; a later process reads it back and calls it
(``Exported.call``), whose lowering is a parse of the stored module, and whose XLA
compilation the persistent cache answers (the cold process runs the same exported module,
so both look up one cache key).

A program is stored under a key of everything that decides it: the function's name, the
structure of its arguments (pytree structure including static fields, every static value,
every array's shape and dtype), the versions of jax, jaxlib, equinox, diffrax, lineax and
numpy, the backend and device kind, the numeric settings JAX traced under (x64, dtype
promotion, matmul precision), equinox's error mode, and a digest of gyrowave's own source
files. The file repeats the key in full and a SHA-256 of the module: a file whose key or
digest does not match, that does not parse, or whose inputs differ from the call's, is
refused (counted in :data:`STATS`, logged) and the program is built again: a stale or
corrupt file costs a compilation, never a wrong program. The directory keeps the
:data:`MAX_FILES` most recently used programs.

Programs are stored only where the persistent cache is enabled in this process
(``GYROWAVE_CACHE_DIR``, ``off`` turns both off) and equinox's checks compile to NaN
(``EQX_ON_ERROR=nan``: host callbacks can be neither cached nor exported). Otherwise, and
for a function whose static values do not print the same in every process, the function
is called as it is.

The file format is this module's own (a JSON header and the serialised module), not
``Exported.serialize``, which needs the ``flatbuffers`` package; it is tied to the JAX
version by the key.
"""

from __future__ import annotations

import collections
import hashlib
import json
import logging
import os
import threading
from collections.abc import Callable
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

from ..compile_cache import enabled_dir

FORMAT = "gyrowave-program 1"
# files kept in programs/ (the least recently used removed past it): every change of
# gyrowave's sources or of a version makes new keys, and the old files would stay
MAX_FILES = 256
MAGIC = b"GYROWAVE-PROGRAM\n"
# what happened to each program asked for in this process: built (traced, lowered and
# exported), loaded (read from a stored file), refused (a stored file rejected, then
# built), plain (not storable: called as it is)
STATS: collections.Counter = collections.Counter()

_log = logging.getLogger(__name__)
_programs: dict[str, Callable] = {}
_locks: dict[str, threading.Lock] = {}
_guard = threading.Lock()
_fixed: list[str] = []  # the process-wide part of every key, computed once


def _source_digest() -> str:
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _versions() -> str:
    if not _fixed:
        import importlib.metadata as md

        names = ("jax", "jaxlib", "equinox", "diffrax", "lineax", "numpy")
        versions = {}
        for name in names:
            try:
                versions[name] = md.version(name)
            except md.PackageNotFoundError:
                versions[name] = None
        device = jax.devices()[0]
        _fixed.append(json.dumps({"versions": versions, "backend": jax.default_backend(),
                                  "device": device.device_kind,
                                  "gyrowave_source": _source_digest()}, sort_keys=True))
    return _fixed[0]


def _error_mode() -> str:
    from equinox import _config  # the mode equinox read at its import

    return str(_config.EQX_ON_ERROR)


def key_text(name: str, args: tuple, compiler_options: dict | None = None
             ) -> tuple[str, list, object, object] | None:
    """The full key of ``name`` called with ``args`` (text), the array leaves, the static
    part and the structure of the arrays; None where the program cannot be stored."""
    dyn, static = eqx.partition(args, eqx.is_array)
    leaves, treedef = jax.tree_util.tree_flatten(dyn)
    static_leaves, static_def = jax.tree_util.tree_flatten(static)
    avals = [(list(np.shape(x)), str(np.asarray(x).dtype if not hasattr(x, "dtype")
                                      else x.dtype)) for x in leaves]
    text = json.dumps({
        "format": FORMAT, "name": name, "arrays": str(treedef), "avals": avals,
        "static": str(static_def), "static_values": [repr(v) for v in static_leaves],
        "x64": bool(jax.config.jax_enable_x64),
        "promotion": str(jax.config.jax_numpy_dtype_promotion),
        "matmul": str(jax.config.jax_default_matmul_precision),
        "eqx_on_error": _error_mode(), "fixed": json.loads(_versions()),
        "compiler_options": dict(compiler_options or {})}, sort_keys=True)
    if " at 0x" in text:  # an object printed by address: no two processes would agree
        return None
    return text, leaves, static, treedef


def _skeleton(tree) -> object:
    """The output structure as JSON (dicts with string keys, tuples, lists, leaves)."""
    if isinstance(tree, dict):
        if not all(isinstance(k, str) for k in tree):
            raise TypeError("stored programs return dicts with string keys")
        return {"dict": {k: _skeleton(v) for k, v in sorted(tree.items())}}
    if isinstance(tree, (tuple, list)):
        return {type(tree).__name__: [_skeleton(v) for v in tree]}
    return "leaf"


def _unskeleton(s) -> object:
    if s == "leaf":
        return 0
    (kind, v), = s.items()
    if kind == "dict":
        return {k: _unskeleton(x) for k, x in v.items()}
    return {"tuple": tuple, "list": list}[kind](_unskeleton(x) for x in v)


def _write(path: Path, text: str, exp) -> None:
    module = exp.mlir_module_serialized
    out_tree = jax.tree_util.tree_unflatten(exp.out_tree, [0] * exp.out_tree.num_leaves)
    header = json.dumps({
        "key": text, "sha256": hashlib.sha256(module).hexdigest(), "fun_name": exp.fun_name,
        "out": _skeleton(out_tree),
        "out_avals": [(list(a.shape), str(a.dtype)) for a in exp.out_avals],
        "platforms": list(exp.platforms), "nr_devices": exp.nr_devices,
        "calling_convention_version": exp.calling_convention_version,
        "module_kept_var_idx": list(exp.module_kept_var_idx),
        "uses_global_constants": exp.uses_global_constants}).encode()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.write_bytes(MAGIC + len(header).to_bytes(8, "little") + header + module)
    os.replace(tmp, path)  # readers see the old file or the whole new one
    _prune(path.parent)


def _prune(where: Path) -> None:
    try:  # another process may be pruning too
        files = sorted(where.glob("*.bin"), key=lambda p: p.stat().st_mtime)
        for old in files[:max(0, len(files) - MAX_FILES)]:
            old.unlink(missing_ok=True)
    except OSError:
        pass


def _read(path: Path, text: str, leaves: list):
    """The Exported stored at ``path`` for key ``text``; raises ValueError if it is not."""
    blob = path.read_bytes()
    if not blob.startswith(MAGIC):
        raise ValueError("not a stored program")
    n = int.from_bytes(blob[len(MAGIC):len(MAGIC) + 8], "little")
    start = len(MAGIC) + 8
    h = json.loads(blob[start:start + n])
    module = blob[start + n:]
    if h["key"] != text:
        raise ValueError("stored under another key (versions, source or structure differ)")
    if hashlib.sha256(module).hexdigest() != h["sha256"]:
        raise ValueError("the module's digest does not match (a damaged file)")
    in_avals = tuple(jax.core.ShapedArray(np.shape(x), np.asarray(x).dtype if not
                                          hasattr(x, "dtype") else x.dtype) for x in leaves)
    out_avals = tuple(jax.core.ShapedArray(tuple(s), np.dtype(d)) for s, d in h["out_avals"])
    out_tree = jax.tree_util.tree_structure(_unskeleton(h["out"]))
    if out_tree.num_leaves != len(out_avals):
        raise ValueError("the output structure does not match its arrays")
    nones_in, nones_out = (None,) * len(in_avals), (None,) * len(out_avals)
    return jax.export.Exported(
        fun_name=h["fun_name"], in_tree=jax.tree_util.tree_structure((tuple(leaves), {})),
        in_avals=in_avals, out_tree=out_tree, out_avals=out_avals,
        _has_named_shardings=True, _in_named_shardings=nones_in,
        _out_named_shardings=nones_out, in_shardings_hlo=nones_in,
        out_shardings_hlo=nones_out,
        nr_devices=h["nr_devices"], platforms=tuple(h["platforms"]), ordered_effects=(),
        unordered_effects=(), disabled_safety_checks=(), mlir_module_serialized=module,
        calling_convention_version=h["calling_convention_version"],
        module_kept_var_idx=tuple(h["module_kept_var_idx"]),
        uses_global_constants=h["uses_global_constants"], _get_vjp=None)


def _caller(exp, name: str, compiler_options: dict | None) -> Callable:
    def call(*leaves):
        return exp.call(*leaves)

    call.__name__ = call.__qualname__ = f"{name}_stored"  # the name JAX's compile log shows
    # the jit's XLA options are not part of the exported module: given again here (the
    # solve's 512-bit vectors, gyrowave.solvers.expint.COMPILER_OPTIONS)
    return jax.jit(call, compiler_options=compiler_options)


def _export(name: str, fn: Callable, static, treedef, leaves: list):
    def flat(*xs):
        return fn(*eqx.combine(jax.tree_util.tree_unflatten(treedef, xs), static))

    flat.__name__ = flat.__qualname__ = name  # the program's name, in JAX's logs too
    structs = [jax.ShapeDtypeStruct(np.shape(x), x.dtype if hasattr(x, "dtype")
                                    else np.asarray(x).dtype) for x in leaves]
    return jax.export.export(jax.jit(flat))(*structs)


def directory() -> Path | None:
    """Where programs are stored: ``programs/`` in the persistent cache's directory, or
    None where this process has not enabled the cache (:mod:`gyrowave.compile_cache`)."""
    where = enabled_dir()
    return None if where is None else Path(where) / "programs"


def forget() -> None:
    """Drop this process's table of programs (not the files): the next call of each reads
    its file again (as a fresh process would)."""
    with _guard:
        _programs.clear()


def path_of(name: str, text: str) -> Path:
    """The file of program ``name`` under key ``text`` (:func:`key_text`)."""
    key = hashlib.sha256(text.encode()).hexdigest()
    return directory() / f"{name.strip('_')}-{key[:40]}.bin"


def _obtain(name: str, fn: Callable, text: str, leaves: list, static, treedef,
            compiler_options: dict | None) -> Callable:
    # fn is exported inside a jit of its own: given without its XLA options (a nested jit
    # may not carry them), which the stored program's jit is given again (_caller)
    path = path_of(name, text)
    if path.is_file():
        try:
            exp = _read(path, text, leaves)
            STATS["loaded"] += 1
            os.utime(path)  # recently used: kept by _prune
            return _caller(exp, name, compiler_options)
        except Exception as e:  # noqa: BLE001  (any damage: refuse it and build again)
            STATS["refused"] += 1
            _log.warning("stored program %s refused (%s: %s); building it again",
                         path.name, type(e).__name__, e)
    exp = _export(name, fn, static, treedef, leaves)
    try:
        _write(path, text, exp)
    except OSError as e:  # a read-only cache: the program still runs
        _log.warning("stored program %s not written: %s", path.name, e)
    STATS["built"] += 1
    return _caller(exp, name, compiler_options)


def program(name: str, fn: Callable, args: tuple, compiler_options: dict | None = None,
            body: Callable | None = None) -> tuple[Callable, list]:
    """The compiled function to call for ``fn(*args)`` and the arrays to call it with:
    ``prog(*leaves)`` equals ``fn(*args)``. ``fn`` is a jitted function whose array
    arguments are traced and everything else static (``equinox.filter_jit``'s rule); the
    stored program where it can be stored (see the module docstring), else ``fn`` itself
    (called with ``args``: ``prog(*leaves)`` with leaves ``args``). ``compiler_options``:
    the XLA options ``fn``'s jit compiles with, which the exported module does not carry;
    the stored program's jit is given them again (and they are part of its key); ``body``,
    ``fn`` without its jit, is then what is exported (JAX refuses XLA options on a jit
    nested in another)."""
    if directory() is None or _error_mode() != "nan":
        STATS["plain"] += 1
        return fn, list(args)
    keyed = key_text(name, args, compiler_options)
    if keyed is None:
        STATS["plain"] += 1
        return fn, list(args)
    text, leaves, static, treedef = keyed
    key = hashlib.sha256(text.encode()).hexdigest()
    prog = _programs.get(key)
    if prog is None:
        with _guard:
            lock = _locks.setdefault(key, threading.Lock())
        with lock:  # one build per program; other programs build meanwhile
            prog = _programs.get(key)
            if prog is None:
                try:
                    prog = _obtain(name, body or fn, text, leaves, static, treedef,
                                   compiler_options)
                except Exception as e:  # noqa: BLE001  (not exportable: run it as it is)
                    _log.warning("program %s not stored (%s: %s)", name, type(e).__name__, e)
                    STATS["plain"] += 1
                    return fn, list(args)
                _programs[key] = prog
    return prog, leaves


def run(name: str, fn: Callable, args: tuple, compiler_options: dict | None = None,
        body: Callable | None = None):
    """``fn(*args)``, through the stored program where there is one (:func:`program`)."""
    prog, leaves = program(name, fn, args, compiler_options, body)
    return prog(*leaves)
