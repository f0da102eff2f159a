"""The ``gyrowave`` command line.

    gyrowave demo [--out DIR] [--quiet]
    gyrowave simulate [CONFIG] [--set SECTION.KEY=VALUE ...] --out RUN.h5
    gyrowave sweep CONFIG [--set ...] --out CUBE.h5 [--resume] [--executor local|dask]
                   [--scheduler ADDRESS | --workers N] [--quiet] [--dry-run]
    gyrowave tune [CONFIG] [--set ...] --tune KEY=LOW:HIGH [--tune ...] [--from CUBE.h5]
                  [--per AXIS] [--limit METRIC<=VALUE ...]
                  [--objective mean_power|rms_power|electrical_power|net_power]
                  --out TUNE.h5 [--overwrite]
    gyrowave hydro compute [CONFIG] [--set ...] --out HYDRO.nc [--omegas LO:HI:N] [--overwrite]
    gyrowave hydro export [CONFIG] [--set ...] --out TABLE.csv [--overwrite]
    gyrowave mission [CONFIG] [--set ...] [--from FILE.h5] [--out MISSION.json] [--overwrite]
    gyrowave plot FIGURE [INPUT.h5 ...] [--set ...] --out FIG.png|.svg|.pdf
                  (tune: TUNE.h5 [CUBE.h5]; schedule: TUNE.h5 of tune --per;
                  power-matrix: PM.h5 of power-matrix --out; ceiling: CEILING.h5)
    gyrowave summary FILE.h5 [--per AXIS] [--csv OUT.csv]
    gyrowave power-matrix CUBE.h5 [--scatter SITE.csv] [--select KEY=VALUE ...] [--out PM.h5]
    gyrowave ceiling [CONFIG] [--set ...] [--omega W ...] [--amplitude A ...]
                     [--gimbal-range RAD] --out CEILING.h5 [--overwrite]

Bad input (a :class:`~gyrowave.config.ConfigError`) or a file-system error prints one line
``gyrowave: error: ...`` naming the key or the path and what is accepted, and exits with
status 2 (no traceback). Anything else is a bug in gyrowave: it prints the traceback and
``gyrowave: internal error ... please report it`` and exits with status 70.
"""

# long: the one entry point, every command's parser and handler beside it (the ceiling's
# command took it past 600 lines; each handler is a few lines calling its module)
from __future__ import annotations

import argparse
import sys
import time
import traceback
from pathlib import Path

_T0 = time.perf_counter()  # the command's start (--dry-run counts its start-up from here)

from .compile_cache import enable_compile_cache, set_error_mode  # noqa: E402  (after _T0)
from .config import ConfigError, load_config, read_toml  # noqa: E402

EXIT_OK = 0  # the command ran and its results are results
EXIT_FAILED = 1  # the command ran, but a result failed or lies outside the model (status not ok)
EXIT_BAD_INPUT = 2  # ConfigError or a file-system error: one line, no traceback
EXIT_INTERNAL = 70  # a bug in gyrowave (EX_SOFTWARE): traceback, please report


def _config_args(p: argparse.ArgumentParser, config_required: bool = False) -> None:
    p.add_argument("config", nargs=None if config_required else "?", default=None,
                   help="TOML configuration file (keys not given take the Table I defaults)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="override one key (repeatable)")


def _check_output(out: str, overwrite: bool, flag: str = "--out",
                  example: str = "run.h5") -> Path:
    """Refuse, before any work, an output that exists (unless ``overwrite``) or whose
    folder does not; the message names ``flag`` (``--csv`` for the summary's table)."""
    path = Path(out)
    if path.is_dir():
        raise ConfigError(f"{flag} {out}: is a folder; expected a file name (e.g. {example})")
    if path.exists() and not overwrite:
        raise ConfigError(f"{flag} {out} exists; pass --overwrite to replace it")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ConfigError(f"{flag} {out}: folder {parent} does not exist")
    return path


def _cmd_simulate(args) -> int:
    from .study.run import simulate

    doc = read_toml(args.config) if args.config is not None else None
    cfg = load_config(args.config, args.overrides, doc=doc)
    if doc is not None and "sweep" in doc:
        print(f"gyrowave: note: {args.config} has a [sweep] section; simulate runs its base "
              "point only (the axes are ignored; `gyrowave sweep` runs the grid)",
              file=sys.stderr)
    _check_output(args.out, args.overwrite)
    enable_compile_cache()
    result = simulate(cfg)
    result.to_hdf5(args.out)
    print(f"{result.summary_line()} -> {args.out}")
    reason = result.outside_reason()
    if reason:  # computed and stored, marked status 5: not a result (exit 1)
        print(f"gyrowave: warning: the run lies outside the model ({reason}); its metrics "
              f"are stored in {args.out} marked status 5 (outside_reason), not a result",
              file=sys.stderr)
    from .edge import solver_settings

    default = solver_settings(cfg).substeps
    if result.solver.fixed_step and result.solver.substeps != default:
        print(f"simulation.substeps = 0 (automatic): {result.solver.substeps} exprk4 "
              f"substeps per output step for this cell (default {default})")
    return EXIT_OK if result.ok else EXIT_FAILED


def _cmd_sweep(args) -> int:
    from .study.grid import load_sweep
    from .study.sweeper import SweepInterrupted, run_sweep, summary_line

    cfg, spec = load_sweep(args.config, args.overrides)
    if args.scheduler and args.workers:
        raise ConfigError("--scheduler and --workers exclude each other: use an existing "
                          "cluster or start a local one")
    if args.scheduler and args.executor != "dask":
        raise ConfigError("--scheduler needs --executor dask")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: expected an integer >= 1")
    enable_compile_cache()
    if args.dry_run:  # the cost, measured on this machine; nothing written
        from .study.sweeper import estimate_lines, estimate_sweep

        startup_s = time.perf_counter() - _T0  # imports and reading the config so far
        est = estimate_sweep(cfg, spec, args.out, resume=args.resume, workers=args.workers,
                             overwrite=args.overwrite)
        est["startup_s"] = startup_s
        print(f"gyrowave sweep {args.config} --dry-run:")
        for line in estimate_lines(est, spec, args.out):
            print(f"  {line}")
        return EXIT_OK
    if args.out is None:
        raise ConfigError("--out CUBE.h5: required (the cube to write); only --dry-run "
                          "runs without it")
    again = " ".join(["gyrowave sweep", args.config, *(f"--set '{o}'" for o in args.overrides),
                      "--out", args.out, "--resume"]
                     + ([f"--executor {args.executor}"] if args.executor != "local" else []))
    try:
        summary = run_sweep(cfg, spec, args.out, resume=args.resume, overwrite=args.overwrite,
                            executor=args.executor, scheduler=args.scheduler,
                            workers=args.workers, progress=False if args.quiet else None)
    except SweepInterrupted as e:  # Ctrl-C: the chunks committed so far are kept
        print(f"gyrowave: {e}: {again}", file=sys.stderr)
        return 130
    except OSError as e:
        if not getattr(e, "__notes__", None):
            raise  # before any work (a cube that cannot be created): one line, exit 2
        # during the run (e.g. the disk filled up): what was committed is kept
        print(f"gyrowave: error: {e}; the cube keeps every chunk committed: {again}",
              file=sys.stderr)
        return 1
    print(summary_line(summary, args.out))
    # cells not computed (status -1) remain: not a finished sweep
    return 1 if summary["not_computed"] else 0


def _cmd_tune(args) -> int:
    from .tuning import tune

    _check_output(args.out, args.overwrite)
    enable_compile_cache()
    result = tune(args.config, args.overrides, tune=args.tune, source=args.source,
                  per=args.per, limits=args.limit, objective=args.objective)
    result.to_hdf5(args.out)
    g = result.grouped()  # a point tune's scalars as one group
    first, *rest = g.lines()
    print("\n".join([f"{first} -> {args.out}", *rest]))
    met = all(g.limits_met) and all(s != "failed" for s in g.stop_reason)
    return EXIT_OK if met else EXIT_FAILED


def _cmd_mission(args) -> int:
    from .budget import mission

    out = _check_output(args.out, args.overwrite) if args.out else None
    if args.source is not None and args.config is not None:
        other = [s for s in read_toml(args.config) if s not in ("mission", "sweep", "tune")]
        if other:
            print(f"gyrowave: note: with --from the case is {args.source}'s; the "
                  f"[{'], ['.join(other)}] of {args.config} are not read (its [mission] is)",
                  file=sys.stderr)
    result = mission(args.config, args.overrides, source=args.source,
                     on_simulate=enable_compile_cache)
    print(result.table())
    if out is not None:
        result.to_json(out)
        print(f"-> {out}")
    return EXIT_OK


def _cmd_ceiling(args) -> int:
    from .study.ceiling import DEFAULT_AMPLITUDES, DEFAULT_OMEGAS, ceiling

    _check_output(args.out, args.overwrite, example="ceiling.h5")
    result = ceiling(args.config, args.overrides, omegas=args.omega or DEFAULT_OMEGAS,
                     amplitudes=args.amplitude or DEFAULT_AMPLITUDES,
                     gimbal_range=args.gimbal_range, progress=None)
    result.to_hdf5(args.out)
    print("\n".join([*result.lines(), f"ceiling ({result.wall_time:.0f} s) -> {args.out}"]))
    return EXIT_OK


def _cmd_demo(args) -> int:
    from .demo import run_demo

    enable_compile_cache()
    return run_demo(Path(args.out), progress=False if args.quiet else None)


def _hydro_out(path: str, suffixes: tuple[str, ...], what: str, overwrite: bool) -> Path:
    """The output path of a hydro subcommand: the right suffix, not an existing file."""
    out = Path(path)
    if out.suffix.lower() not in suffixes:
        raise ConfigError(f"--out {path}: {what} is written as {' or '.join(suffixes)}; "
                          f"name the file with that suffix")
    if out.exists() and not overwrite:
        raise ConfigError(f"--out {path} exists; pass --overwrite to replace it")
    return out


def _radiation_fit(cfg, table):
    """(A_inf record, the fit's record with its realisation, or None; the error text)."""
    from .hydro import radiation
    from .hydro.table import load_a_inf

    try:
        a_inf = load_a_inf(cfg)
    except ConfigError as e:
        return None, None, str(e)
    c = table.to_columns()
    try:
        fit = radiation.fit_radiation(c["omega"], c["added_mass"], c["radiation_damping"],
                                      a_inf["a_inf_kg_m2"])
    except radiation.RadiationFitError as e:
        return a_inf, None, f"the radiation fit failed: {e}"
    return a_inf, {**radiation.fit_record(fit), "a_inf_source": a_inf["source"]}, None


def _cmd_hydro_export(args) -> int:
    import json

    from .hydro import radiation
    from .hydro.table import A_INF_COMMENT, UNITS, default_provenance, load_table, write_csv

    cfg = load_config(args.config, args.overrides)
    out = _hydro_out(args.out, (".csv",), "the exported table", args.overwrite)
    side = out.with_suffix(".radiation.json")
    if side.exists() and not args.overwrite:
        raise ConfigError(f"{side} (the radiation fit beside --out) exists; pass --overwrite "
                          "to replace it")
    table = load_table(cfg)
    comments = [f"gyrowave hydrodynamic table, source: {table.source}",
                "units: " + ", ".join(f"{c} [{UNITS[c]}]" for c in table.columns),
                "M5(t) = a * excitation_amplitude * cos(omega t + excitation_phase), "
                "wave crest at x = 0 at t = 0; coefficients about the CoG"]
    if table.source == "default":
        prov = default_provenance()
        conv = prov.get("convergence", {})
        comments.append("provenance: " + prov.get("description", ""))
        comments.append(f"capytaine {prov.get('capytaine_version')}, inputs: "
                        + ", ".join(f"{k}={v}" for k, v in prov.get("inputs", {}).items()
                                    if not isinstance(v, list | dict)))
        for band, rec in (("", conv), (" (8.25 to 16 rad/s)", conv.get("extension", {}))):
            if rec:
                comments.append(f"estimated remaining relative error{band}: " + ", ".join(
                    f"{k} {v:.2%}" for k, v in rec.get("est_remaining_rel_error", {}).items()))
    a_inf, fit, problem = _radiation_fit(cfg, table)
    if a_inf is not None:
        comments.append(f"{A_INF_COMMENT} = {a_inf['a_inf_kg_m2']!r}")
        comments.append(f"A_inf [kg m^2] (pitch, omega = inf) from {a_inf['source']}")
    if fit is not None:
        comments += radiation.describe(fit) + [f"radiation fit realisation: {side.name}"]
    write_csv(table, out, comments=comments)
    lo, hi = table.omega_range
    print(f"hydrodynamic table ({table.source}): {len(table.to_columns()['omega'])} "
          f"frequencies, {lo:g} to {hi:g} rad/s -> {out}")
    if fit is None:
        print(f"no radiation fit: {problem}", file=sys.stderr)
        return EXIT_OK if a_inf is None else EXIT_FAILED
    side.write_text(json.dumps(fit, indent=2) + "\n")
    for line in radiation.describe(fit):
        print(line)
    print(f"radiation fit realisation (A, B, C, K(s)) -> {side}")
    return EXIT_OK


def _cmd_hydro_compute(args) -> int:
    from .hydro import bem
    from .hydro.table import A_INF_ATTR

    cfg = load_config(args.config, args.overrides)
    out = _hydro_out(args.out, (".nc",), "the Capytaine dataset", args.overwrite)
    omegas = bem.parse_omegas(args.omegas)
    a, h = cfg.auv, cfg.hydro
    hull = dict(length=a.length, diameter=a.diameter, submergence=h.submergence,
                vcg_from_top=a.vcg_from_top, lcg_from_bow=a.lcg_from_bow,
                panel_size=h.panel_size)
    try:
        ds = bem.compute_dataset(omegas, progress=sys.stderr.isatty(), roll=True, **hull)
        inf = bem.compute_infinite_frequency(roll=True, **hull)  # A_inf, the same mesh
    except ValueError as e:  # bem's own checks of the hull and the frequencies
        raise ConfigError(f"hydro compute: {e}") from None
    ds.attrs[A_INF_ATTR] = inf["A55_inf"]
    ds.attrs["gyrowave_roll_a_inf_kg_m2"] = inf["A44_inf"]
    bem.write_netcdf(ds, out)
    print(f"Capytaine dataset for submergence {h.submergence:g} m, {len(omegas)} frequencies "
          f"{omegas[0]:g} to {omegas[-1]:g} rad/s and omega = inf (A_inf = "
          f"{inf['A55_inf']:.4f} kg m^2), {ds.attrs['gyrowave_nb_panels']} panels "
          f"-> {out} (use it with the same hull settings and --set hydro.source={out})")
    return EXIT_OK


def _cmd_plot(args) -> int:
    from .plots import FIGURES
    from .plots.style import check_out, save

    out = check_out(args.out)
    fn, kind = FIGURES[args.figure]
    inputs = list(args.inputs)
    if kind == "none" and inputs:
        raise ConfigError(f"plot {args.figure}: takes no input file (it is computed; use "
                          "--set to change the case)")
    if kind == "cube" and len(inputs) != 1:
        raise ConfigError(f"plot {args.figure}: expected one cube (INPUT.h5 from "
                          "`gyrowave sweep`)")
    if kind == "cubes" and len(inputs) == 1:
        raise ConfigError(f"plot {args.figure}: expected two or more cubes of different "
                          "simulation.coupling on one grid, or none (computed)")
    if kind == "tune" and len(inputs) not in (1, 2):
        raise ConfigError(f"plot {args.figure}: expected one tune record (TUNE.h5 from "
                          "`gyrowave tune`) and optionally one cube (CUBE.h5) for the map")
    if kind == "schedule" and len(inputs) != 1:
        raise ConfigError(f"plot {args.figure}: expected one schedule record (TUNE.h5 from "
                          "`gyrowave tune --from CUBE.h5 --per AXIS`)")
    if kind == "matrix" and (len(inputs) != 1 or args.config or args.overrides
                             or args.metric):
        raise ConfigError(f"plot {args.figure}: expected one power matrix (PM.h5 from "
                          "`gyrowave power-matrix --out`) and no --config, --set or --metric")
    if kind == "ceiling" and (len(inputs) != 1 or args.config or args.overrides):
        raise ConfigError(f"plot {args.figure}: expected one ceiling record (CEILING.h5 "
                          "from `gyrowave ceiling --out`) and no --config or --set")
    if kind in ("tune", "schedule") and args.config is not None:
        raise ConfigError(f"plot {args.figure}: --config has no use (the case is the "
                          "record's; --set changes a computed map)")
    if kind == "schedule" and (args.overrides or args.metric):
        raise ConfigError(f"plot {args.figure}: draws the record as it is; takes no --set "
                          "or --metric")
    if kind == "regimes" and (not inputs or args.config or args.overrides):
        raise ConfigError(f"plot {args.figure}: expected one or more cubes swept with "
                          "simulation.lyapunov = true (a row each) and no --config or --set")
    enable_compile_cache()
    if kind == "none":
        fig = fn(args.config, args.overrides)
    elif kind == "regimes":
        fig = fn(inputs)
    elif kind == "cube":
        fig = fn(inputs[0], args.metric or "mean_power")
    elif kind == "tune":
        fig = fn(inputs[0], inputs[1] if len(inputs) == 2 else None, args.overrides,
                 args.metric)
    elif kind in ("schedule", "matrix", "ceiling"):
        fig = fn(inputs[0])
    elif kind == "runs":
        fig = fn(inputs or None, args.config, args.overrides)
    else:
        fig = fn(inputs or None, args.config, args.overrides,
                 metric=args.metric or "mean_power")
    save(fig, out)
    print(f"{args.figure} -> {out}")
    return EXIT_OK


def _cmd_summary(args) -> int:
    from .report import build

    if args.csv is not None:
        _check_output(args.csv, args.overwrite, "--csv", "table.csv")
    table = build(args.file, args.per, per_flag="--per")
    print(table)
    if args.csv is not None:
        table.to_csv(args.csv)
        print(f"-> {args.csv}")
    return EXIT_OK


def _cmd_power_matrix(args) -> int:
    from .study.power_matrix import power_matrix

    out = _check_output(args.out, args.overwrite, example="pm.h5") if args.out else None
    select = {}
    for item in args.select:
        key, sep, value = item.partition("=")
        try:
            select[key.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise ConfigError(f"--select {item!r}: expected KEY=VALUE, a value of a cube "
                              "axis (e.g. --select pto.damping=0.3)")
    pm = power_matrix(args.cube, select=select, scatter=args.scatter)
    print("\n".join(pm.lines()))
    if out is not None:
        pm.to_hdf5(out)
        print(f"-> {out}")
    return EXIT_OK


def _add_power_matrix(sub) -> None:
    """The ``gyrowave power-matrix`` subcommand and its arguments."""
    p = sub.add_parser("power-matrix", help="a cube over Hs x Tp (or Te) x seeds reduced to "
                       "the IEC TS 62600-100 power matrix, and a site's mean power and annual "
                       "energy", description="Reduces mean_power over wave.seed per "
                       "(wave.significant_height, wave.peak_period or wave.energy_period) "
                       "bin: mean, std, count, min, max, the excluded cells counted; with "
                       "--scatter, the site's mean power (sum P x occurrence) and annual "
                       "energy (8 766 h x it).")
    p.add_argument("cube", metavar="CUBE.h5", help="a sweep cube over "
                   "wave.significant_height and wave.peak_period (or wave.energy_period)")
    p.add_argument("--scatter", metavar="SITE.csv", help="a scatter table (occurrence over "
                   "Hm0 x Te or Hs x Tp bins); 'example': the shipped example site "
                   "(gyrowave/data/scatter_example.csv)")
    p.add_argument("--select", action="append", default=[], metavar="KEY=VALUE",
                   help="fix another cube axis at one of its values (repeatable); axes not "
                   "selected are kept as a dimension of the tables")
    p.add_argument("--out", default=None, metavar="PM.h5", help="also write the matrix "
                   "(HDF5)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=_cmd_power_matrix)


def _add_demo(sub) -> None:
    """The ``gyrowave demo`` subcommand and its arguments."""
    p = sub.add_parser("demo", help="the paper's study end to end on the defaults: the "
                       "8 000-cell grid, the headline case, figures")
    p.add_argument("--out", default="gyrowave-demo", help="output folder (default: %(default)s)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_demo)


def _add_simulate(sub) -> None:
    """The ``gyrowave simulate`` subcommand and its arguments."""
    p = sub.add_parser("simulate", help="one trajectory to an HDF5 run file")
    _config_args(p)
    p.add_argument("--out", required=True, help="run file to write (HDF5)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=_cmd_simulate)


def _add_sweep(sub) -> None:
    """The ``gyrowave sweep`` subcommand and its arguments."""
    p = sub.add_parser("sweep", help="a grid of cells to an HDF5 cube ([sweep.axes] in CONFIG)")
    _config_args(p, config_required=True)
    p.add_argument("--out", default=None, help="cube to write (HDF5; required but with "
                   "--dry-run)")
    p.add_argument("--dry-run", action="store_true",
                   help="print cells, chunks, memory, cube size and an estimated wall time "
                        "(a short calibration on this machine), and write nothing")
    p.add_argument("--resume", action="store_true",
                   help="complete an interrupted cube (same config), computing only missing cells")
    p.add_argument("--overwrite", action="store_true", help="replace an existing cube")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="where chunks run (default: in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler of an existing cluster")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local: threads (default: one per core); dask: start a local "
                        "cluster of N worker processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)


def _add_tune(sub) -> None:
    """The ``gyrowave tune`` subcommand and its arguments."""
    p = sub.add_parser("tune", help="gradient-based tuning of the PTO (damping, spin, ...) "
                       "to maximise the power, one point or a schedule over a cube axis")
    _config_args(p)
    p.add_argument("--tune", action="append", default=[], required=True, metavar="KEY=LOW:HIGH",
                   help="a tuned key and its bounds (repeatable), e.g. pto.damping=0.1:10")
    p.add_argument("--from", dest="source", metavar="CUBE.h5",
                   help="start from this cube's best distinct local maxima (its config is "
                        "the base)")
    p.add_argument("--per", metavar="AXIS", help="tune separately for every value of this "
                   "cube axis (a control schedule), all in one vmapped optimisation")
    p.add_argument("--limit", action="append", default=[], metavar="METRIC<=VALUE",
                   help="a limit on peak_power [W], pitch_amplitude, precession_max or "
                        "precession_min [rad] (repeatable; also >=)")
    # = gyrowave.tuning.spec.OBJECTIVES (not imported here: it loads JAX; test_losses checks)
    p.add_argument("--objective", choices=("mean_power", "rms_power", "electrical_power",
                                           "net_power"), default="mean_power",
                   help="what to maximise: the gross PTO power, its rms, the generator's "
                        "electrical power or the net power (electrical less the spin "
                        "motor's; the losses' keys: docs/theory.md, 'Losses and net "
                        "power') (default: %(default)s)")
    p.add_argument("--out", required=True, help="tune record to write (HDF5)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=_cmd_tune)


def _add_mission(sub) -> None:
    """The ``gyrowave mission`` subcommand and its arguments."""
    p = sub.add_parser("mission", help="the energy budget of a harvested power: recharge "
                       "time, specific power, flywheel energy, mission extension "
                       "([mission] in CONFIG)")
    _config_args(p)
    p.add_argument("--from", dest="source", metavar="FILE.h5",
                   help="the power of a run file, a cube's best cell (status OK) or a tune "
                        "or schedule record (default: mission.harvested_power, else the "
                        "config simulated)")
    p.add_argument("--out", default=None, metavar="MISSION.json",
                   help="also write the budget as JSON (values, units, source)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=_cmd_mission)


def _add_hydro(sub) -> None:
    """The ``gyrowave hydro`` subcommand and its arguments."""
    hydro = sub.add_parser("hydro", help="hydrodynamic coefficients (Capytaine)")
    hsub = hydro.add_subparsers(dest="hydro_command", required=True)
    p = hsub.add_parser("compute", help="run Capytaine for the hull in the config")
    _config_args(p)
    p.add_argument("--out", required=True, help="Capytaine NetCDF dataset to write (.nc)")
    p.add_argument("--omegas", metavar="LO:HI:N|W1,W2,...",
                   help="frequencies [rad/s] (default: the shipped table's 122, 0.2 to "
                        "16 rad/s); omega = inf (A_inf) is always solved too")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    p.set_defaults(func=_cmd_hydro_compute)
    p = hsub.add_parser("export", help="write the table in use as CSV (units and "
                        "provenance in '#' comment lines)")
    _config_args(p)
    p.add_argument("--out", required=True, help="CSV file to write (.csv)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    p.set_defaults(func=_cmd_hydro_export)


def _add_ceiling(sub) -> None:
    """The ``gyrowave ceiling`` subcommand (gyrowave.study.ceiling) and its arguments."""
    p = sub.add_parser("ceiling", help="the share of the absorption limit that tuning B_g, "
                       "the spin and the PTO spring reaches, against the wave amplitude")
    _config_args(p)
    p.add_argument("--omega", type=float, action="append", metavar="W",
                   help="a wave frequency [rad/s] (repeatable; default 4.0, 4.76, 5.7)")
    p.add_argument("--amplitude", type=float, action="append", metavar="A",
                   help="a wave amplitude [m] (repeatable; default twelve from 0.0001 to 0.15)")
    p.add_argument("--gimbal-range", type=float, default=1.5, metavar="RAD",
                   help="the precession's largest excursion from upright [rad] (default 1.5)")
    p.add_argument("--out", required=True, help="ceiling record to write (HDF5)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=_cmd_ceiling)


def _add_plot(sub) -> None:
    """The ``gyrowave plot`` subcommand and its arguments."""
    from .plots import FIGURES

    p = sub.add_parser("plot", help="a figure from a cube, run files, the table, or computed",
                       description="Figures: " + ", ".join(FIGURES) + ". power-map reads a "
                       "cube; response reads run files (none: Fig. 10's pair, computed); "
                       "coupling reads cubes of two or more readings (none: computed); tune "
                       "reads a tune record and optionally a cube for its map (none: "
                       "computed); schedule reads a schedule record (tune --per); "
                       "power-matrix reads a PM.h5 (power-matrix --out); ceiling a "
                       "CEILING.h5 (ceiling --out); the "
                       "others are computed from the config and --set.")
    p.add_argument("figure", choices=list(FIGURES), metavar="FIGURE",
                   help="one of: " + ", ".join(FIGURES))
    p.add_argument("inputs", nargs="*", metavar="INPUT.h5",
                   help="cube(s), run file(s) or a tune record (and a cube)")
    p.add_argument("--config", default=None, help="TOML configuration file (computed figures)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="override one key (repeatable)")
    p.add_argument("--metric", default=None,
                   choices=("mean_power", "rms_power", "electrical_power", "net_power"),
                   help="power shown on maps (default: mean_power, for tune the record's "
                        "objective; the paper's Fig. 11 is rms; net_power: with losses, "
                        "docs/theory.md section 14)")
    p.add_argument("--out", required=True, help="figure to write: .png, .svg or .pdf")
    p.set_defaults(func=_cmd_plot)


def _add_summary(sub) -> None:
    """The ``gyrowave summary`` subcommand and its arguments."""
    p = sub.add_parser("summary", help="a table with units of a run file, cube or tune "
                       "record: the best cell (per --per value), the metrics, the limit and "
                       "bound status",
                       description="Prints a table with units: for a run file its cell, "
                       "metrics and status; for a sweep cube the best cell (highest "
                       "mean_power of status ok), overall or per value of --per, with every "
                       "metric, its share of the absorption limit, the status counts and the "
                       "grid edge it sits on; for a tune record each group's tuned values, "
                       "objective, limits (measured, met) and the keys on a bound.")
    p.add_argument("file", metavar="FILE.h5", help="a run file, sweep cube or tune record")
    p.add_argument("--per", metavar="AXIS", help="a cube axis: the best cell per value of it "
                   "(a tune record: its own --per axis)")
    p.add_argument("--csv", metavar="OUT.csv", help="also write the table as CSV (header "
                   "'name [unit]', full precision)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --csv file")
    p.set_defaults(func=_cmd_summary)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gyrowave",
        description="Gyroscopic wave-energy harvester inside an AUV: simulate, sweep, explain.")
    from . import __version__
    parser.add_argument("--version", action="version", version=f"gyrowave {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_demo(sub)
    _add_simulate(sub)
    _add_sweep(sub)
    _add_tune(sub)
    _add_mission(sub)
    _add_hydro(sub)
    _add_plot(sub)
    _add_summary(sub)
    _add_power_matrix(sub)
    _add_ceiling(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one ``gyrowave`` command; returns its exit status (EXIT_* above, 0 for success)."""
    # Equinox's runtime checks become NaN (a failed cell) instead of host callbacks, which
    # JAX's persistent compilation cache refuses to store: set here, at the entry point,
    # before any command imports equinox (which reads it once; gyrowave.compile_cache)
    set_error_mode(always=True)
    parser = build_parser()
    args = parser.parse_args(argv)
    from .spelling import command_line

    try:
        with command_line():  # errors name this command's flags
            return args.func(args)
    except ConfigError as e:
        print(f"gyrowave: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:  # a file that cannot be read or written: name it and why
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"gyrowave: error: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception:  # a bug, not bad input: never disguised as one
        traceback.print_exc()
        print(f"gyrowave: internal error in `gyrowave {args.command}` (a bug, not bad input); "
              "please report it with the traceback above", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
