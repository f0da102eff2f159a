"""Scatter tables: how often each sea state occurs at a site, over (Hm0, Te) or (Hs, Tp) bins.

The CSV layout (``gyrowave power-matrix --scatter SITE.csv``; the shipped example is
``gyrowave/data/scatter_example.csv``)::

    # lines starting with '#' are comments: the source, the units, how it was made
    significant_height_low,significant_height_high,energy_period_low,energy_period_high,occurrence
    0.05,0.1,1.5,1.75,0.0123
    ...

one row per bin: its significant-height bin [low, high) [m], its period bin [low, high) [s]
(columns ``energy_period_*`` for Te bins, the IEC TS 62600-100 way, or ``peak_period_*``
for Tp bins), and its ``occurrence``: any non-negative weights (a fraction of the time,
or hours a year), normalised here to sum to 1 (the total as given is kept: ``total``).
The bins of each axis tile a range without gaps or overlaps (each bin's high edge is the
next bin's low edge); a combination of bins not listed occurs never (occurrence 0); a
bin listed twice is refused. Every malformed table is one :class:`ConfigError` naming the
file, the line and what is accepted.

A cube value lies in a bin when low <= value < high (:meth:`Scatter.bin_of`).
"""

from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ConfigError

HEIGHT = "significant_height"
PERIODS = ("energy_period", "peak_period")
KEY_OF = {HEIGHT: "wave.significant_height", "energy_period": "wave.energy_period",
          "peak_period": "wave.peak_period"}
SYMBOL = {"wave.significant_height": "Hm0", "wave.energy_period": "Te",
          "wave.peak_period": "Tp"}
EXAMPLE = "example"  # the name that reads the shipped table
_REL = 1e-9  # edges that agree to this (relative) are one edge (round-off of a CSV)


@dataclass(frozen=True)
class Scatter:
    """A site's occurrence over (height, period) bins; edges [m] and [s], occurrence summing
    to 1 over (height bins, period bins)."""

    height_edges: np.ndarray  # (n_h + 1,) [m]
    period_edges: np.ndarray  # (n_t + 1,) [s]
    period_key: str  # "wave.energy_period" or "wave.peak_period"
    occurrence: np.ndarray  # (n_h, n_t), normalised
    total: float  # the occurrences' sum as given (1, or hours)
    comments: tuple[str, ...]  # the file's '#' lines, without the '#'
    path: str
    sha256: str

    @property
    def height_centres(self) -> np.ndarray:
        """Bin centres [m]."""
        return 0.5 * (self.height_edges[1:] + self.height_edges[:-1])

    @property
    def period_centres(self) -> np.ndarray:
        """Bin centres [s]."""
        return 0.5 * (self.period_edges[1:] + self.period_edges[:-1])

    @staticmethod
    def bin_of(edges: np.ndarray, values) -> np.ndarray:
        """The bin index of each value (low <= value < high), -1 outside every bin."""
        v = np.asarray(values, dtype=float)
        i = np.searchsorted(edges, v, side="right") - 1
        return np.where((v >= edges[0]) & (v < edges[-1]), i, -1)

    def source_line(self) -> str:
        """The first comment line that says where the table comes from, else the path."""
        for c in self.comments:
            if c.lower().startswith("source"):
                return c
        return self.path


def _edges(lows: list[float], highs: list[float], what: str, path) -> np.ndarray:
    """The edges of an axis's bins from every row's [low, high): distinct bins, tiling."""
    pairs = sorted(set(zip(lows, highs)))
    for lo, hi in pairs:
        if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo >= 0):
            raise ConfigError(f"{path}: {what} bin [{lo:g}, {hi:g}): need 0 <= low < high")
    edges = [pairs[0][0]]
    for lo, hi in pairs:
        if abs(lo - edges[-1]) > _REL * max(1.0, abs(lo)):
            raise ConfigError(f"{path}: {what} bins do not tile a range: a bin starts at "
                              f"{lo:g} where the previous one ends at {edges[-1]:g} "
                              "(bins must not overlap or leave gaps)")
        edges.append(hi)
    return np.asarray(edges)


def example_path() -> Path:
    """The shipped example table (gyrowave/data/scatter_example.csv; ``--scatter example``)."""
    from importlib import resources

    return Path(str(resources.files("gyrowave") / "data" / "scatter_example.csv"))


def read_scatter(path: str | Path) -> Scatter:
    """Read a scatter table (module docstring; ``"example"``: the shipped one,
    :func:`example_path`); :class:`ConfigError` for any malformed one, naming the file (and
    the line)."""
    path = example_path() if str(path) == EXAMPLE else Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ConfigError(f"--scatter {path}: cannot be read ({e.strerror or e})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"--scatter {path}: not a text (UTF-8) CSV file") from None
    lines = text.splitlines()
    comments = tuple(ln.lstrip("#").strip() for ln in lines if ln.startswith("#"))
    body = [(n, ln) for n, ln in enumerate(lines, 1) if ln.strip() and not ln.startswith("#")]
    if not body:
        raise ConfigError(f"--scatter {path}: no header line and no rows")
    header = [h.strip() for h in next(csv.reader([body[0][1]]))]
    period = [p for p in PERIODS if f"{p}_low" in header]
    need = [f"{HEIGHT}_low", f"{HEIGHT}_high"]
    if len(period) != 1:
        raise ConfigError(f"--scatter {path}: the header {','.join(header)!r} needs the "
                          f"period bins of exactly one of {', '.join(PERIODS)} "
                          "(columns NAME_low, NAME_high)")
    need += [f"{period[0]}_low", f"{period[0]}_high", "occurrence"]
    missing = [c for c in need if c not in header]
    if missing:
        raise ConfigError(f"--scatter {path}: missing column(s) {', '.join(missing)}; "
                          f"expected {','.join(need)}")
    col = {c: header.index(c) for c in need}
    rows = []
    for n, ln in body[1:]:
        cells = next(csv.reader([ln]))
        try:
            rows.append([float(cells[col[c]]) for c in need])
        except (ValueError, IndexError):
            raise ConfigError(f"--scatter {path}, line {n}: {ln!r}: expected {len(need)} "
                              f"numbers ({','.join(need)})") from None
    if not rows:
        raise ConfigError(f"--scatter {path}: a header but no rows")
    a = np.asarray(rows)
    occ = a[:, 4]
    if not np.all(np.isfinite(occ)) or np.any(occ < 0):
        bad = int(np.flatnonzero(~(np.isfinite(occ) & (occ >= 0)))[0])
        raise ConfigError(f"--scatter {path}, line {body[1 + bad][0]}: occurrence "
                          f"{occ[bad]!r}; accepted: a finite number >= 0")
    total = float(occ.sum())
    if not total > 0:
        raise ConfigError(f"--scatter {path}: the occurrences sum to 0; nothing occurs")
    h_edges = _edges(list(a[:, 0]), list(a[:, 1]), HEIGHT, path)
    t_edges = _edges(list(a[:, 2]), list(a[:, 3]), period[0], path)
    table = np.zeros((len(h_edges) - 1, len(t_edges) - 1))
    seen = np.zeros(table.shape, bool)
    hi = np.searchsorted(h_edges, a[:, 0] * (1 + _REL) + _REL, side="right") - 1
    ti = np.searchsorted(t_edges, a[:, 2] * (1 + _REL) + _REL, side="right") - 1
    for r, (i, j) in enumerate(zip(hi, ti)):
        if seen[i, j]:
            raise ConfigError(f"--scatter {path}, line {body[1 + r][0]}: the bin "
                              f"{HEIGHT} [{a[r, 0]:g}, {a[r, 1]:g}) x {period[0]} "
                              f"[{a[r, 2]:g}, {a[r, 3]:g}) is listed twice")
        seen[i, j] = True
        table[i, j] = occ[r]
    return Scatter(height_edges=h_edges, period_edges=t_edges, period_key=KEY_OF[period[0]],
                   occurrence=table / total, total=total, comments=comments, path=str(path),
                   sha256=hashlib.sha256(raw).hexdigest())


def write_scatter(path: str | Path, height_edges, period_edges, occurrence,
                  period: str = "energy_period", comments=(), fmt: str = "%.10g") -> None:
    """Write ``occurrence`` (n_h, n_t) over the bins of ``height_edges`` [m] and
    ``period_edges`` [s] as a scatter CSV (bins of occurrence 0 left out; ``comments``
    first, each prefixed with '# ')."""
    if period not in PERIODS:
        raise ConfigError(f"period = {period!r}; accepted: {', '.join(PERIODS)}")
    he, te = np.asarray(height_edges, float), np.asarray(period_edges, float)
    occ = np.asarray(occurrence, float)
    with open(path, "w", newline="") as f:
        for c in comments:
            f.write(f"# {c}\n")
        f.write(f"{HEIGHT}_low,{HEIGHT}_high,{period}_low,{period}_high,occurrence\n")
        for i, j in zip(*np.nonzero(occ)):
            f.write(",".join(fmt % v for v in (he[i], he[i + 1], te[j], te[j + 1], occ[i, j]))
                    + "\n")
