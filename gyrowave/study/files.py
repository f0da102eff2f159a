"""gyrowave's HDF5 files: what a file is, and reading one while a sweep writes it.

:func:`file_kind` says what a file is (a sweep cube, a run file, a tune record, another
HDF5 file) for every reader (``gyrowave.open_cube``, ``gyrowave.summary``, ``--resume``,
``gyrowave mission --from``, the plots); :func:`expect_kind` refuses the wrong kind with
one line. :func:`open_h5` opens a file also while its writer holds it (SWMR read, or a
killed writer's flag); :class:`WriteLock` is the one writer's advisory lock and
:func:`clear_stale_flags` clears the flag a killed writer left (see
:mod:`gyrowave.study.cube`, "A cube being written").
"""

from __future__ import annotations

import os
import struct
import time
from pathlib import Path

import h5py

from ..config import HDF5_SIGNATURE, ConfigError

CUBE = "a gyrowave sweep cube (HDF5 written by `gyrowave sweep` or gyrowave.sweep)"
RUN = "a gyrowave run file (HDF5 written by `gyrowave simulate` or RunResult.to_hdf5)"
TUNE = "a gyrowave tune record (HDF5 written by `gyrowave tune` or TuneResult.to_hdf5)"
EXPECTED = {"cube": CUBE, "run": RUN, "tune": TUNE}
# what each kind is, in a few words (messages: "x.h5: is a run file; expected ...")
KIND_TEXT = {"cube": "a sweep cube", "run": "a run file", "tune": "a tune record",
             "hdf5": "an HDF5 file of another kind"}


class InputFileError(ConfigError):
    """An input file is missing, unreadable, or not the kind of gyrowave file expected (bad
    input like a bad config value: the CLI prints its one line and exits with status 2)."""


def file_kind(path: str | Path) -> str:
    """'cube', 'run', 'tune' (a tune record) or 'hdf5' (another HDF5 file); raises
    :class:`InputFileError` for a missing file or one that is not HDF5. A cube a sweep is
    writing is read too (:func:`open_h5`)."""
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: no such file")
    try:
        with open_h5(p) as f:
            if "sweep" in f.attrs and "config" in f.attrs:
                return "cube"
            if "t" in f and "config" in f.attrs:
                return "run"
            if "tuned" in f.attrs and "config" in f.attrs:
                return "tune"
            return "hdf5"
    except OSError:
        raise InputFileError(f"{p}: not a readable HDF5 file (corrupt or another format)"
                             ) from None


def expect_kind(path: str | Path, kind: str) -> Path:
    """``path`` as a Path if it is a file of ``kind`` ('cube', 'run', 'tune'); else
    :class:`InputFileError`: "x.h5: is a run file; expected a gyrowave sweep cube (...)"."""
    expected = EXPECTED[kind]
    try:
        found = file_kind(path)
    except InputFileError as e:
        raise InputFileError(f"{e}; expected {expected}") from None
    if found != kind:
        raise InputFileError(f"{path}: is {KIND_TEXT[found]}; expected {expected}")
    return Path(path)


IN_USE = "is in use by another process"


class CubeInUse(ConfigError):
    """The cube is being written by another process (or held open by one)."""


def _lookup3(data: bytes, initval: int = 0) -> int:
    """Bob Jenkins' lookup3 ``hashlittle``, the checksum HDF5 puts on its metadata."""
    m = 0xFFFFFFFF

    def rot(x, k):
        return ((x << k) | (x >> (32 - k))) & m

    n = len(data)
    a = b = c = (0xDEADBEEF + n + initval) & m
    k = data
    while n > 12:
        w0, w1, w2 = struct.unpack_from("<III", k)
        a, b, c = (a + w0) & m, (b + w1) & m, (c + w2) & m
        a = (a - c) & m; a ^= rot(c, 4); c = (c + b) & m  # noqa: E702
        b = (b - a) & m; b ^= rot(a, 6); a = (a + c) & m  # noqa: E702
        c = (c - b) & m; c ^= rot(b, 8); b = (b + a) & m  # noqa: E702
        a = (a - c) & m; a ^= rot(c, 16); c = (c + b) & m  # noqa: E702
        b = (b - a) & m; b ^= rot(a, 19); a = (a + c) & m  # noqa: E702
        c = (c - b) & m; c ^= rot(b, 4); b = (b + a) & m  # noqa: E702
        n -= 12
        k = k[12:]
    if n == 0:
        return c
    w0, w1, w2 = struct.unpack("<III", k + bytes(12 - n))
    a, b, c = (a + w0) & m, (b + w1) & m, (c + w2) & m
    c ^= b; c = (c - rot(b, 14)) & m  # noqa: E702
    a ^= c; a = (a - rot(c, 11)) & m  # noqa: E702
    b ^= a; b = (b - rot(a, 25)) & m  # noqa: E702
    c ^= b; c = (c - rot(b, 16)) & m  # noqa: E702
    a ^= c; a = (a - rot(c, 4)) & m  # noqa: E702
    b ^= a; b = (b - rot(a, 14)) & m  # noqa: E702
    c ^= b; c = (c - rot(b, 24)) & m  # noqa: E702
    return c


def _superblock(head: bytes) -> tuple[int, int, int] | None:
    """(flags offset, checksum offset, flags) of a version 2/3 superblock at offset 0, or
    None (another version, or not HDF5)."""
    if not head.startswith(HDF5_SIGNATURE) or len(head) < 12 or head[8] not in (2, 3):
        return None
    end = 12 + 4 * head[9]  # four addresses of head[9] bytes each, then the checksum
    if len(head) < end + 4:
        return None
    return 11, end, head[11]


def clear_stale_flags(path: str | Path) -> bool:
    """Clear the "open for write" flags a killed writer left in the superblock (what
    ``h5clear -s`` does); True if cleared. Only while no process has the file open in
    HDF5 (an exclusive ``flock`` probe succeeds: HDF5 readers and writers hold one), and
    only if the stored checksum verifies, so nothing but a stale flag is ever changed.
    Call it holding the :class:`WriteLock` (no live SWMR writer, which holds no flock)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: leave it to h5clear
        return False
    fd = os.open(path, os.O_RDWR)
    try:
        head = os.pread(fd, 64, 0)
        sb = _superblock(head)
        if sb is None or sb[2] == 0:
            return False
        flag_at, sum_at, _ = sb
        if struct.unpack_from("<I", head, sum_at)[0] != _lookup3(head[:sum_at]):
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False  # open in HDF5 somewhere (e.g. a reader): not stale, or not now
        try:
            new = head[:flag_at] + b"\0" + head[flag_at + 1:sum_at]
            os.pwrite(fd, new + struct.pack("<I", _lookup3(new)), 0)
            os.fsync(fd)
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
        return True
    finally:
        os.close(fd)


class WriteLock:
    """The advisory lock of the one process writing a cube (exclusive, non-blocking).

    Linux: an open-file-description lock (``F_OFD_SETLK``) on the cube itself, which
    neither HDF5's own ``flock`` nor closing another descriptor of the file affects;
    elsewhere ``lockf``. Released by :meth:`release` or when the process ends.
    Raises :class:`CubeInUse` if another process holds it.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.fd: int | None = None
        try:
            import fcntl
        except ImportError:  # not POSIX: HDF5's own file lock is the only guard
            return
        fd = os.open(self.path, os.O_RDWR)
        try:
            if hasattr(fcntl, "F_OFD_SETLK"):  # struct flock: type, whence, start, len, pid
                fcntl.fcntl(fd, fcntl.F_OFD_SETLK,
                            struct.pack("hhqqi4x", fcntl.F_WRLCK, os.SEEK_SET, 0, 0, 0))
            else:
                fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise CubeInUse(f"{self.path} {IN_USE} (a sweep is writing it); wait for it to "
                            "finish or stop it, then run again (--resume completes it)"
                            ) from None
        self.fd = fd

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # closing the descriptor releases the lock
            self.fd = None

    def __enter__(self) -> WriteLock:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def in_use_error(path, err: OSError) -> CubeInUse:
    """The :class:`CubeInUse` of an HDF5 lock error on ``path`` (one line, what to do)."""
    return CubeInUse(f"{path} {IN_USE} (HDF5: {str(err).split('(', 1)[-1].rstrip(')')}); "
                     "close it there (e.g. a notebook's open Dataset) or wait for it")


def open_h5(path: str | Path, wait_s: float = 2.0):
    """Open a gyrowave HDF5 file for reading (an ``h5py.File``), also while a sweep writes
    it (SWMR read: the committed cells) or after a writer was killed.

    A file held exclusively by another process (being created, or written without SWMR)
    is retried for ``wait_s`` [s], then refused as :class:`CubeInUse`. Other errors (no
    such file, not HDF5) raise the ``OSError`` of h5py.
    """
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return h5py.File(path, "r")
        except OSError as e:
            err = e
        text = str(err)
        if "already open for write" in text:  # a SWMR writer, or a killed writer's flag
            try:
                return h5py.File(path, "r", swmr=True)
            except OSError as e:
                err, text = e, str(e)
        if "unable to lock file" not in text and "already open for write" not in text:
            raise err
        if time.monotonic() > deadline:
            raise in_use_error(path, err) from None
        time.sleep(0.05)
