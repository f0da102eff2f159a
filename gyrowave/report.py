"""``gyrowave summary FILE.h5`` and ``gyrowave.summary(...)``: a table, with units, of any
result: a run file, a sweep cube or a tune record (or the objects behind them:
:class:`~gyrowave.study.run.RunResult`, the Dataset of :func:`gyrowave.sweep`,
:class:`~gyrowave.tuning.TuneResult`).

    run file     one row: the cell (ω, B_g, spin, coupling), every metric, the share of the
                 absorption limit, the status
    sweep cube   the best cell (highest ``mean_power``, or with losses ``net_power``, among
                 the cells of status ok) over
                 the whole cube, or one per value of ``per`` (a cube axis); every metric
                 there, the share of the absorption limit, the status, the grid edge the
                 cell sits on (a best cell on an edge may have its optimum beyond it), and
                 how many cells of each status the cube (or the ``per`` value) holds
    tune record  one row per group (one, or one per value of its ``--per`` axis): the tuned
                 values, the objective, the mean power and the absorption limit, each
                 limit's measured value and whether the limits were met, the tuned keys on
                 a bound of their box ("pto.damping at its upper bound 10"), how the
                 optimisation stopped, and (tuned from a cube) the cube's best cell

Everything is read from the file, generically: a metric is any dataset over the cube's
axes (or, in a run file, any attribute with a ``units_<name>`` companion), its unit the
``units`` attribute, the status texts the file's ``status_codes`` attribute (a run file's
``status_text``). A metric or a status code added to the engine shows up here unchanged.

The table prints as text (``str``), renders as HTML in Jupyter, and writes as CSV (a
header row of ``name [unit]``) with :meth:`Summary.to_csv`, or becomes a pandas DataFrame
(:meth:`Summary.to_dataframe`).
"""

from __future__ import annotations

from pathlib import Path

from .config import ConfigError
from .summaries import Summary, html_table, of_data, of_file, read_h5, run_summary  # noqa: F401

# ------------------------------------------------------------------------------ the entry


def build(source, per: str | None = None, *, per_flag: str = "per =") -> Summary:
    """The :class:`Summary` of ``source``; bad input raises ConfigError naming
    ``per_flag`` ("--per" for the CLI, "per =" for Python)."""
    if isinstance(source, str | Path):
        return of_file(source, per, per_flag)
    return of_data(*_from_object(source), per, per_flag)


def _from_object(obj):
    """(kind, datasets, attributes, name) of a result object: a RunResult, the Dataset of a
    cube, or any result that writes its own file (``to_hdf5``: a TuneResult), read back."""
    from .study.run import RunResult

    if isinstance(obj, RunResult):
        return "run", {}, obj.attributes(), "RunResult"
    if hasattr(obj, "data_vars") and "swept_keys" in getattr(obj, "attrs", {}):
        data = {k: (obj[k].values, dict(obj[k].attrs)) for k in obj.variables}
        return "cube", data, dict(obj.attrs), "the cube"
    if callable(getattr(obj, "to_hdf5", None)):
        import tempfile

        from .study.files import file_kind

        with tempfile.TemporaryDirectory(prefix="gyrowave-") as tmp:
            p = Path(tmp) / "result.h5"
            obj.to_hdf5(p)
            kind = file_kind(p)
            data, attrs = read_h5(p)
        if kind in ("run", "cube", "tune"):
            return kind, data, attrs, type(obj).__name__
    raise ConfigError(f"summary of {type(obj).__name__}: expected a path to a run file, "
                      "sweep cube or tune record, a RunResult, a TuneResult or the Dataset "
                      "of gyrowave.sweep / gyrowave.open_cube")


def summary(source, per: str | None = None, csv: str | Path | None = None) -> Summary:
    """A table, with units, of a run file, sweep cube or tune record (a path), or of a
    :class:`RunResult`, :class:`TuneResult` or cube Dataset.

    Parameters
    ----------
    source : the file (HDF5 written by gyrowave) or the result object.
    per : a cube axis ("wave.omega"): the best cell per value of it; a tune record's own
        ``--per`` axis. None: the whole cube's best cell, or every group of a record.
    csv : also write the table there as CSV (header ``name [unit]``).

    Returns
    -------
    :class:`Summary` (prints as text, renders as HTML in Jupyter, ``to_dataframe()``).
    Raises :class:`ConfigError` on bad input (a missing file, another kind of file, an axis
    the cube does not have).
    """
    if csv is not None:  # before any work: a folder that is not there, or a folder given
        where = Path(csv)
        parent = where.parent if str(where.parent) else Path(".")
        if where.is_dir():
            raise ConfigError(f"csv = {str(csv)!r}: is a folder; expected a file name "
                              "(e.g. csv='table.csv')")
        if not parent.is_dir():
            raise ConfigError(f"csv = {str(csv)!r}: folder {parent} does not exist")
    s = build(source, per)
    if csv is not None:
        s.to_csv(csv)
    return s
