"""The tables of :func:`gyrowave.summary`, one per kind of result, from what a file holds.

:class:`Summary` (a table with units: text, HTML, CSV, a DataFrame), and the table of a
run file (:func:`run_summary`), of a sweep cube and of a tune record, each read
generically from the file's datasets and attributes; :func:`of_file` reads any of them.
Below the results (:mod:`gyrowave.study.run` renders a RunResult with it): it imports no
result class. The entry, with the objects, is :mod:`gyrowave.report`.
"""

from __future__ import annotations

import csv as _csv
import dataclasses
import html
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .config import ConfigError
from .solvers.status import STATUS_OK

# The columns of a cell shown first, in this order; the other metrics follow in the file's
# order (solve.METRICS for the engine's own, then any other).
LEAD = ("mean_power", "rms_power", "peak_power", "power_bound")
SHARE = "share_of_limit"  # mean_power / power_bound [1]
HEAD_KEYS = ("wave.omega", "pto.damping", "flywheel.spin_rpm")


@dataclasses.dataclass
class Summary:
    """A result as a table: ``columns`` with their ``units``, ``rows`` of values (float,
    int, bool or str), a ``title`` saying what was read and ``notes`` (one line each)."""

    title: str
    columns: list[str]
    units: list[str]
    rows: list[list[Any]]
    notes: list[str] = dataclasses.field(default_factory=list)

    def headers(self) -> list[str]:
        """``name [unit]`` per column (no unit for text columns)."""
        return [f"{c} [{u}]" if u else c for c, u in zip(self.columns, self.units)]

    def __str__(self) -> str:
        cells = [[_fmt(v) for v in row] for row in self.rows]
        lines = [self.title]
        if len(self.rows) == 1:  # one record: a name, value, unit list reads better
            width = max(len(c) for c in self.columns)
            lines += [f"  {c:<{width}}  {v}" + (f" {u}" if u and u != "1" else "")
                      for c, u, v in zip(self.columns, self.units, cells[0])]
        else:
            head = [self.columns, [f"[{u}]" if u else "" for u in self.units]]
            widths = [max(len(str(r[j])) for r in head + cells) for j in range(len(self.columns))]
            for r in head + cells:
                lines.append("  ".join(f"{str(v):>{w}}" for v, w in zip(r, widths)).rstrip())
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    __repr__ = __str__

    def _repr_html_(self) -> str:
        if len(self.rows) == 1:  # one record: a row per column
            return html_table(self.title, ["", "value", "unit"],
                              [[c, _fmt(v), u] for c, u, v in
                               zip(self.columns, self.units, self.rows[0])], self.notes)
        return html_table(self.title, self.headers(), [[_fmt(v) for v in r] for r in self.rows],
                          self.notes)

    def to_csv(self, path: str | Path) -> Path:
        """Write the table as CSV: one header row of ``name [unit]``, values at full
        precision; the title and notes are not written."""
        path = Path(path)
        with open(path, "w", newline="") as f:
            w = _csv.writer(f)
            w.writerow(self.headers())
            for row in self.rows:
                w.writerow([repr(float(v)) if isinstance(v, float) else v for v in row])
        return path

    def to_dataframe(self):
        """The rows as a pandas DataFrame, columns named ``name [unit]``."""
        import pandas as pd

        return pd.DataFrame(self.rows, columns=self.headers())

    def column(self, name: str) -> list[Any]:
        """One column's values, by its name (without the unit)."""
        if name not in self.columns:
            raise KeyError(f"{name!r}: not a column; columns: {', '.join(self.columns)}")
        j = self.columns.index(name)
        return [r[j] for r in self.rows]


def html_table(title: str, headers: list[str], rows: list[list[str]],
               notes: list[str] = ()) -> str:
    """A small HTML table (Jupyter's rich display): a caption, a header row, the rows."""
    esc = html.escape
    out = [f"<table><caption style='text-align:left'>{esc(title)}</caption>",
           "<tr>" + "".join(f"<th>{esc(h)}</th>" for h in headers) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{esc(str(v))}</td>" for v in r) + "</tr>" for r in rows]
    out.append("</table>")
    out += [f"<p>note: {esc(n)}</p>" for n in notes]
    return "\n".join(out)


def _fmt(v) -> str:
    """A value as printed: floats to 4 significant digits, integral ones exactly (a bound of
    40 000 rpm prints 40000, not 4e+04)."""
    if isinstance(v, bool | np.bool_):
        return "yes" if v else "no"
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        v = float(v)
        if not math.isfinite(v):
            return str(v)
        if v == round(v) and abs(v) < 1e7:
            return f"{v:.0f}"
        if 1e-3 <= abs(v) < 1e6:  # 4 significant digits, more before the point, no exponent
            text = f"{v:.{max(0, 3 - math.floor(math.log10(abs(v))))}f}"
            return text.rstrip("0").rstrip(".") if "." in text else text
        return f"{v:.4g}"
    return str(v)


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def _status_texts(attrs: Mapping) -> dict[int, str]:
    raw = attrs.get("status_codes")
    if raw is None:
        from .study.cube import STATUS_CODES

        return dict(STATUS_CODES)
    return {int(k): v for k, v in json.loads(_text(raw)).items()}


# ------------------------------------------------------------------------------ the readers


def read_h5(path: Path) -> tuple[dict, dict]:
    """(datasets as {name: (array, attrs)}, file attributes) of a result file."""
    import h5py

    from .study.files import open_h5

    data = {}
    # open_h5: also a cube that a sweep is writing (SWMR read). Status first: a sweep
    # commits a cell's status last, so every cell with a status read here has its data.
    with open_h5(path) as f:
        attrs = {k: f.attrs[k] for k in f.attrs}

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and not name.startswith("bookkeeping"):
                data[name] = (obj[()], {k: obj.attrs[k] for k in obj.attrs
                                        if k not in ("DIMENSION_LIST", "REFERENCE_LIST",
                                                     "CLASS", "NAME")})
        if isinstance(f.get("status"), h5py.Dataset):
            visit("status", f["status"])
        f.visititems(lambda name, obj: None if name == "status" else visit(name, obj))
    return data, attrs


def _unit(attrs: Mapping) -> str:
    return _text(attrs.get("units", ""))


def _share(mean, bound) -> float:
    return float(mean) / float(bound) if np.isfinite(bound) and bound > 0 else float("nan")


def _metric_order(names) -> list[str]:
    from .solvers.solve import METRICS
    from .solvers.status import CHAOS_METRICS

    names = list(names)
    known = [m for m in (*LEAD, *METRICS, *CHAOS_METRICS) if m in names]
    return list(dict.fromkeys(known + [n for n in names if n not in known]))


def run_summary(attrs: Mapping, name: str) -> Summary:
    """The table of a run file's attributes (or :meth:`RunResult.attributes`)."""
    from .config import config_from_toml

    cfg = config_from_toml(_text(attrs["config"]))
    metrics = _metric_order(k[len("units_"):] for k in attrs
                            if k.startswith("units_") and k != "units_status")
    cols = [*HEAD_KEYS, "simulation.coupling"]
    units = [_key_unit(k) for k in HEAD_KEYS] + [""]
    row: list[Any] = [float(getattr(getattr(cfg, k.split(".")[0]), k.split(".")[1]))
                      for k in HEAD_KEYS] + [cfg.simulation.coupling]
    from .sea import SEA_METRICS

    for m in metrics:
        if m in attrs and not (m in SEA_METRICS and np.isnan(float(attrs[m]))):
            cols.append(m)  # (a regular wave's sea metrics, NaN, are left out)
            units.append(_text(attrs[f"units_{m}"]))
            row.append(_regime_word(attrs[m]) if m == "regime" else float(attrs[m]))
    if "mean_power" in attrs and "power_bound" in attrs:
        cols.append(SHARE)
        units.append("1")
        row.append(_share(attrs["mean_power"], attrs["power_bound"]))
    cols.append("status")
    units.append("")
    row.append(_text(attrs.get("status_text", attrs.get("status", ""))))
    notes = [n for n in (_text(attrs.get("precession_note", "")),) if n]
    from .config import wave_text  # the wave as stated (T, H beside omega)

    return Summary(f"{name}: a run file (one trajectory), {wave_text(cfg.wave, fmt='g')}",
                   cols, units, [row], notes)


def _key_unit(key: str) -> str:
    from .config import key_info

    try:
        return key_info(key)["unit"] or ""
    except ConfigError:
        return ""


def _cube_summary(data: dict, attrs: Mapping, name: str, per: str | None,
                  per_flag: str) -> Summary:
    keys = json.loads(_text(attrs["swept_keys"]))
    axes = {k: np.asarray(data[k][0], dtype=float) for k in keys}
    shape = tuple(len(v) for v in axes.values())
    if "status" not in data or "mean_power" not in data:
        raise ConfigError(f"{name}: a sweep cube without status or mean_power")
    status = np.asarray(data["status"][0])
    if status.dtype.kind == "f":  # xarray masks the fill value (not computed) as NaN
        status = np.where(np.isnan(status), -1, status).astype(int)
    metrics = _metric_order(k for k, (v, _) in data.items()
                            if k not in keys and k != "status" and np.shape(v) == shape)
    texts = _status_texts(attrs)
    gross = np.asarray(data["mean_power"][0], dtype=float)
    rank = "mean_power"  # with losses (the net power differs somewhere): best by net power
    if "net_power" in data and np.shape(data["net_power"][0]) == shape and np.any(
            (np.asarray(data["net_power"][0], dtype=float) != gross) & (status == STATUS_OK)):
        rank = "net_power"
    power = np.where(status == STATUS_OK, np.asarray(data[rank][0], dtype=float), np.nan)
    if per is not None and per not in keys:
        raise ConfigError(f"{per_flag} {per}: not an axis of {name}; its axes: "
                          f"{', '.join(keys)}")
    groups = [(None, ())] if per is None else [
        (float(v), ((keys.index(per), i),)) for i, v in enumerate(axes[per])]
    cols = (([per] if per else []) + [k for k in keys if k != per] + metrics
            + ([SHARE] if "power_bound" in data else []) + ["status", "cells", "grid edge"])
    units = (([_unit(data[per][1])] if per else [])
             + [_unit(data[k][1]) for k in keys if k != per]
             + [_unit(data[m][1]) or "1" for m in metrics]
             + (["1"] if "power_bound" in data else []) + ["", "", ""])
    rows = []
    for value, fixed in groups:
        sel = [slice(None)] * len(keys)
        for j, i in fixed:
            sel[j] = slice(i, i + 1)
        sub = power[tuple(sel)]
        counts = _counts(status[tuple(sel)], texts)
        row: list[Any] = [value] if per else []
        if np.all(np.isnan(sub)):
            row += [float("nan")] * (len(keys) - bool(per) + len(metrics)
                                     + ("power_bound" in data))
            row += ["no cell ok", counts, ""]
            rows.append(row)
            continue
        local = np.unravel_index(int(np.nanargmax(sub)), sub.shape)
        idx = tuple(int(s.start or 0) + int(i) for s, i in zip(sel, local))
        row += [float(axes[k][idx[j]]) for j, k in enumerate(keys) if k != per]
        row += [_regime_word(data[m][0][idx]) if m == "regime" else _scalar(data[m][0][idx])
                for m in metrics]
        if "power_bound" in data:
            row.append(_share(data["mean_power"][0][idx], data["power_bound"][0][idx]))
        row.append(texts.get(int(status[idx]), str(int(status[idx]))))
        row.append(counts)
        edge = [f"{k} {'lowest' if idx[j] == 0 else 'highest'} {_fmt(float(axes[k][idx[j]]))}"
                for j, k in enumerate(keys) if k not in (per, "wave.seed")
                and len(axes[k]) > 1 and idx[j] in (0, len(axes[k]) - 1)]  # seeds: no range
        row.append(", ".join(edge))
        rows.append(row)
    n_ok = int(np.sum(status == STATUS_OK))
    what = (f"the best cell (highest {rank} of status ok) per {per}" if per else
            f"the best cell (highest {rank} of status ok)")
    title = (f"{name}: a sweep cube of {status.size} cells over {' x '.join(keys)} "
             f"({n_ok} ok); {what}")
    notes = []
    if "regime" in data:  # the chaos indicator (simulation.lyapunov)
        notes.append(f"regime (docs/theory.md section 15): {_regime_counts(data['regime'][0])}")
    if any(r[-1] for r in rows):
        notes.append("grid edge: the best cell lies on the edge of the swept range of that "
                     "axis; the optimum may lie beyond it (extend the axis)")
    return Summary(title, cols, units, rows, notes)


def _regime_word(code) -> str:
    from .solvers.status import REGIME_TEXT, regime_code

    code = regime_code(float(np.asarray(code).item()))
    return REGIME_TEXT.get(code, str(code))


def _regime_counts(regime) -> str:
    regime = np.asarray(regime, dtype=float)  # xarray may mask the fill value as NaN
    words = [_regime_word(v) for v in regime.ravel()]
    return ", ".join(f"{words.count(w)} {w}" for w in dict.fromkeys(sorted(words)))


def _counts(status: np.ndarray, texts: dict[int, str]) -> str:
    codes, n = np.unique(np.asarray(status).ravel(), return_counts=True)
    return ", ".join(f"{int(c)} {texts.get(int(k), str(int(k)))}" for k, c in zip(codes, n))


def _scalar(v):
    v = np.asarray(v).item()
    return float(v) if isinstance(v, float) else v


def _tune_summary(data: dict, attrs: Mapping, name: str, per: str | None,
                  per_flag: str) -> Summary:
    if _text(attrs.get("status", "")) != "complete":
        raise ConfigError(f"{name}: the tune run that wrote this record did not finish")
    tuned = json.loads(_text(attrs["tuned"]))  # [key, lo, hi, scale]
    limits = json.loads(_text(attrs.get("limits", "[]")))
    rec_per = _text(attrs.get("per", ""))
    if per is not None and per != rec_per:
        raise ConfigError(f"{per_flag} {per}: {name} is a tune record "
                          + (f"over {rec_per}; give {per_flag} {rec_per} or none" if rec_per
                             else "of one point (no --per axis); give no per axis"))
    objective = _text(attrs.get("objective", "mean_power"))
    lim_metrics = [m for m in (s.split("<=")[0].split(">=")[0] for s in limits)]
    hist_unit = {k.removeprefix("history_"): _unit(a) for k, (_, a) in data.items()
                 if k.startswith("history_")}

    def group_values(field):
        if rec_per:
            return [_scalar(v) for v in np.atleast_1d(data[field][0])]
        key = {"objective": "objective_value"}.get(field, field)
        return [_scalar(attrs[key])] if key in attrs else [float("nan")]

    cols, units, columns = [], [], []
    if rec_per:
        cols.append(rec_per)
        units.append(_unit(data[rec_per][1]))
        columns.append([float(v) for v in data[rec_per][0]])
    for key, *_ in tuned:
        cols.append(key)
        units.append(hist_unit.get(key, _key_unit(key)))
        columns.append(group_values(key))
    for m in dict.fromkeys([objective, "mean_power", "power_bound"]):
        cols.append(m)
        units.append(_unit(data[m][1]) if rec_per and m in data else "W")
        columns.append(group_values(m))
    cols.append(SHARE)
    units.append("1")
    mp, pb = columns[cols.index("mean_power")], columns[cols.index("power_bound")]
    columns.append([_share(a, b) for a, b in zip(mp, pb)])
    if "cube_best" in attrs:  # tuned from a cube: its best cell per group, for comparison
        cols.append("cube_best")
        units.append(_unit(data["cube_best"][1]) if rec_per and "cube_best" in data else "W")
        columns.append(group_values("cube_best"))
    n = len(columns[0])
    for m, text in zip(lim_metrics, limits):
        field = f"limit_{m}"
        cols.append(f"{m} ({text})")
        units.append(hist_unit.get(field, "1"))
        columns.append([float(v) for v in np.atleast_1d(data[field][0])] if rec_per and
                       field in data else group_values(field))
    for field, unit in (("limits_met", ""), ("converged", ""), ("trustworthy", ""),
                        ("iterations", ""), ("stop_reason", "")):
        cols.append(field)
        units.append(unit)
        vals = group_values(field)
        if field in ("limits_met", "converged", "trustworthy"):
            vals = [bool(v) for v in vals]
        columns.append([_text(v) if isinstance(v, bytes) else v for v in vals])
    cols.append("on a bound")
    units.append("")
    on_bound = []
    for g in range(n):
        at = []
        for key, lo, hi, _scale in tuned:
            v = columns[cols.index(key)][g]
            for end, word in ((lo, "lower"), (hi, "upper")):
                if np.isfinite(v) and abs(v - end) <= 1e-6 * max(abs(end), abs(hi - lo)):
                    at.append(f"{key} at its {word} bound {_fmt(float(end))}")
        on_bound.append(", ".join(at))
    columns.append(on_bound)
    rows = [[c[g] for c in columns] for g in range(n)]
    title = (f"{name}: a tune record, {', '.join(k for k, *_ in tuned)} tuned for "
             f"{objective}" + (f" per {rec_per} ({n} values)" if rec_per else " (one point)"))
    notes = []
    reason = _text(attrs.get("reason", ""))
    if reason:
        notes.append(reason)
    return Summary(title, cols, units, rows, notes)


def of_file(path: str | Path, per: str | None = None, per_flag: str = "per =") -> Summary:
    """The :class:`Summary` of a run file, sweep cube or tune record at ``path`` (its kind
    from :func:`gyrowave.study.files.file_kind`); bad input raises ConfigError naming
    ``per_flag``."""
    from .study.files import InputFileError, file_kind

    path = Path(path)
    kind = file_kind(path)
    if kind == "hdf5":
        raise InputFileError(f"{path}: is an HDF5 file of another kind; expected a "
                             "gyrowave run file, sweep cube or tune record")
    try:
        data, attrs = read_h5(path)
    except OSError as e:
        raise InputFileError(f"{path}: cannot be read: {e}") from None
    return of_data(kind, data, attrs, path.name, per, per_flag)


def of_data(kind: str, data: dict, attrs: Mapping, name: str, per: str | None,
            per_flag: str) -> Summary:
    """The :class:`Summary` of a result of ``kind`` ('run', 'cube', 'tune') read as
    ``data`` (datasets) and ``attrs`` (attributes), named ``name``."""
    if kind == "run":
        if per is not None:
            raise ConfigError(f"{per_flag} {per}: {name} is a run file (one cell); give no "
                              "per axis")
        return run_summary(attrs, name)
    if kind == "cube":
        return _cube_summary(data, attrs, name, per, per_flag)
    return _tune_summary(data, attrs, name, per, per_flag)
