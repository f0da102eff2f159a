"""Figures: what is drawn is the data of the input (cube, run file, table, solver), and bad
input files get one line. Computed figures run short (20 s) to stay cheap."""

import matplotlib.collections as mcoll
import numpy as np
import pytest

import gyrowave
from gyrowave import plots
from gyrowave.cli import main
from gyrowave.config import ConfigError, key_info

SHORT = {"simulation.duration": 20.0, "simulation.average_from": 10.0, "simulation.ramp": 5.0}
SHORT_SET = [f"{k}={v}" for k, v in SHORT.items()]


def _meshes(ax):
    return [c for c in ax.collections if isinstance(c, mcoll.QuadMesh)]


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run.h5"
    gyrowave.simulate(None, {**SHORT, "flywheel.spin_rpm": 30000.0}).to_hdf5(out)
    return out


def test_power_map_draws_the_cube(cube3):
    ds = gyrowave.open_cube(cube3)
    fig = plots.power_map(cube3)
    axes = fig.axes
    for k, rpm in enumerate(ds["flywheel.spin_rpm"].values):
        (mesh,) = _meshes(axes[k])
        expected = ds["mean_power"].sel({"flywheel.spin_rpm": rpm}).transpose(
            "pto.damping", "wave.omega").values
        np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(expected.shape),
                                      expected)
        assert axes[k].get_yscale() == "log"  # log-spaced damping
    cols = 3  # two panels and the summary: x labelled below each column, y at the left
    for k in range(2):
        assert axes[k].get_xlabel() == ("wave frequency ω [rad/s]" if k + cols >= 2 else "")
        assert axes[k].get_ylabel() == ("PTO damping B_g [N m s]" if k % cols == 0 else "")
    # the best cell is starred where the cube's maximum is
    i = np.unravel_index(int(np.nanargmax(ds["mean_power"].values)), ds["mean_power"].shape)
    stars = [ln for ax in axes for ln in ax.lines if ln.get_marker() == "*"]
    assert len(stars) == 1
    assert stars[0].get_xdata()[0] == ds["wave.omega"].values[i[0]]
    assert stars[0].get_ydata()[0] == ds["pto.damping"].values[i[1]]
    # cells whose window has not settled (|transient_share| or
    # |power_drift_share| > 1 %, solve.not_settled) are hatched, each cell
    # once, its rectangle spanning the cell; the legend names the mark and its count
    order = ("flywheel.spin_rpm", "pto.damping", "wave.omega")
    share = ds["transient_share"].transpose(*order).values
    drift = ds["power_drift_share"].transpose(*order).values
    mean = ds["mean_power"].transpose(*order).values
    with np.errstate(invalid="ignore"):
        expected = np.isfinite(mean) & ((np.abs(share) > 0.01) | (np.abs(drift) > 0.01))
    np.testing.assert_array_equal(fig.gyrowave_data["not_settled"], expected)
    for k in range(2):
        hatched = [c for c in axes[k].collections if hasattr(c, "gyrowave_cells")]
        marked = np.zeros(expected[k].shape, bool)
        for c in hatched:
            assert c.get_hatch() == plots.maps.CELL_MARKS["not_settled"]["hatch"]
            marked[c.gyrowave_cells] = True
            for path, (j, i) in zip(c.get_paths(), zip(*c.gyrowave_cells, strict=True),
                                    strict=True):
                box = path.get_extents(c.get_transform() - axes[k].transData)
                assert box.x0 < ds["wave.omega"].values[i] < box.x1
                assert box.y0 < ds["pto.damping"].values[j] < box.y1
        np.testing.assert_array_equal(marked, expected[k])
    texts = [t.get_text() for lg in (*fig.legends, *(a.get_legend() for a in axes))
             if lg is not None for t in lg.get_texts()]
    if expected.any():
        assert f"not settled (|transient share| > 1% or |power drift| > 1%):\n" \
               f"{expected.sum()} of {expected.size} " \
               "cells" in texts, texts
    # the last panel: best power per omega and the absorption limit
    best, bound = axes[2].lines[0], axes[2].lines[1]
    np.testing.assert_array_equal(best.get_ydata(),
                                  ds["mean_power"].max(["pto.damping", "flywheel.spin_rpm"]))
    np.testing.assert_allclose(bound.get_ydata(), ds["power_bound"].max(
        ["pto.damping", "flywheel.spin_rpm"]), rtol=1e-12)


def test_power_map_of_a_cube_without_spin_axis_and_rms(cube3):
    ds = gyrowave.open_cube(cube3).isel({"flywheel.spin_rpm": 1}, drop=True)
    fig = plots.power_map(ds, "rms_power")
    (mesh,) = _meshes(fig.axes[0])
    expected = ds["rms_power"].transpose("pto.damping", "wave.omega").values
    np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(expected.shape),
                                  expected)
    one = ds.isel({"pto.damping": 0}, drop=True)
    with pytest.raises(ConfigError, match="two or more axes"):
        plots.power_map(one)


def test_response_draws_the_run(run_file):
    r = gyrowave.open_run(run_file)
    fig = plots.response([run_file])
    prec, power = fig.axes[0].lines[0], fig.axes[1].lines[0]
    t = r["t"].values
    z = t >= t[-1] - 4 * 2 * np.pi / 4.76  # the last four wave periods
    np.testing.assert_array_equal(prec.get_xdata(), t[z])
    np.testing.assert_array_equal(prec.get_ydata(), np.degrees(r["precession"].values[z]))
    np.testing.assert_array_equal(power.get_ydata(), r["power"].values[z])
    # the mean line is the run's mean power; the spectrum peaks at the wave frequency
    assert fig.axes[1].lines[1].get_ydata()[0] == r.attrs["mean_power"]
    spec = fig.axes[2].lines[0]
    f, a = spec.get_xdata(), spec.get_ydata()
    assert abs(f[np.argmax(a)] - 4.76) < 2 * np.pi / 10  # one frequency bin of 10 s


def test_hydro_draws_the_table():
    from gyrowave.hydro.table import default_table

    cols = default_table().to_columns()
    fig = plots.hydro()
    a, ph, a55, b55 = (ax.lines[0] for ax in fig.axes[:4])
    np.testing.assert_array_equal(a55.get_xdata(), cols["omega"])
    np.testing.assert_array_equal(a55.get_ydata(), cols["added_mass"])
    np.testing.assert_array_equal(b55.get_ydata(), cols["radiation_damping"])
    np.testing.assert_allclose(a.get_ydata(), 0.1 * cols["excitation_amplitude"])
    np.testing.assert_allclose(ph.get_ydata(), np.degrees(cols["excitation_phase"]))


def test_verification_matches_the_exact_solution():
    fig = plots.verification(overrides=SHORT, omegas=[2.0, 4.76, 7.0])
    d = fig.gyrowave_data
    assert np.all(d["r2"] > 0.9999)  # the paper's criterion, against the exact solution
    # (a) is the flywheel-at-rest run of gyrowave.simulate at 0.6 Hz
    r = gyrowave.simulate(None, {**SHORT, "flywheel.spin_rpm": 0.0,
                                 "wave.omega": 2 * np.pi * 0.6})
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), np.degrees(r.pitch),
                               rtol=1e-9, atol=1e-12)
    # steady amplitudes, once the ramp is over, agree with the exact from-rest solution
    np.testing.assert_allclose(d["numerical_amplitude"], d["exact_amplitude"], rtol=1e-3)


def test_precession_phase_plot_is_the_run():
    fig = plots.precession(overrides=SHORT, spins=[10000.0, 20000.0], phase_spins=(20000.0,))
    r = gyrowave.simulate(None, {**SHORT, "wave.omega": 4.76, "pto.damping": 0.3,
                                 "flywheel.spin_rpm": 20000.0})
    w = r.t >= 10.0
    line = fig.axes[0].lines[0]
    np.testing.assert_allclose(line.get_xdata(), np.degrees(r.precession[w]), rtol=1e-9)
    (mesh,) = _meshes(fig.axes[1])
    assert np.asarray(mesh.get_array()).size == 2 * np.sum(
        fig.gyrowave_data["freq"] <= 4 * 4.76)


def test_low_frequency_shows_each_reading_with_its_mean_power():
    fig = plots.low_frequency(overrides=SHORT, dampings=(1.0,), spectrum_dampings=[1.0, 3.0])
    res = fig.gyrowave_data["results"]
    assert set(res) == {"conservative", "published"}
    r = gyrowave.simulate(None, {**SHORT, "wave.omega": 2 * np.pi * 0.16,
                                 "flywheel.spin_rpm": 35000.0, "pto.damping": 1.0,
                                 "simulation.coupling": "published"})
    titles = [ax.get_title("left") for ax in fig.axes]
    assert any(f"mean {r.mean_power:.3g} W" in t for t in titles), titles


def test_coupling_draws_each_reading_on_one_grid(tmp_path):
    grid = {"wave.omega": [3.0, 4.76], "pto.damping": [0.3, 3.0]}
    cubes = {c: gyrowave.sweep(None, grid, overrides={**SHORT, "simulation.coupling": c},
                               progress=False)
             for c in ("conservative", "published")}
    fig = plots.coupling(cubes)
    for k, name in enumerate(cubes):
        (mesh,) = _meshes(fig.axes[k])
        # results only: a cell outside the model (the published reading's at 3 rad/s, whose
        # gimbal leaves (0, pi)) is drawn grey, not as a power
        ds = cubes[name]
        expected = ds["mean_power"].where(ds["status"] == gyrowave.STATUS_OK).transpose(
            "pto.damping", "wave.omega").values
        np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(2, 2), expected)
    assert np.any(cubes["published"]["status"] == gyrowave.STATUS_OUTSIDE_MODEL)
    share = next(m for ax in fig.axes for m in _meshes(ax)
                 if ax.get_title("left").startswith("published (eq. 9)\ncreated"))
    np.testing.assert_array_equal(np.asarray(share.get_array()).reshape(2, 2),
                                  cubes["published"]["energy_residual"].transpose(
                                      "pto.damping", "wave.omega").values)
    with pytest.raises(ConfigError, match="two or more readings"):
        plots.coupling({"conservative": cubes["conservative"]})


def test_coupling_cubes_cover_every_accepted_reading(monkeypatch):
    seen = []
    monkeypatch.setattr(gyrowave.api, "sweep", lambda cfg, **kw: seen.append(
        cfg.simulation.coupling))
    plots.coupling_cubes(overrides=SHORT)
    assert seen == list(key_info("simulation.coupling")["choices"])


def test_cli_plot_writes_each_format_and_refuses_bad_files(cube3, run_file, tmp_path,
                                                           capsys):
    svg = tmp_path / "map.svg"
    assert main(["plot", "power-map", str(cube3), "--out", str(svg)]) == 0
    assert svg.read_text().lstrip().startswith("<?xml")
    pdf = tmp_path / "resp.pdf"
    assert main(["plot", "response", str(run_file), "--out", str(pdf)]) == 0
    assert pdf.read_bytes()[:4] == b"%PDF"
    capsys.readouterr()
    cases = [
        (["plot", "power-map", str(tmp_path / "nope.h5"), "--out", str(svg)],
         "nope.h5: no such file; expected a gyrowave sweep cube"),
        (["plot", "power-map", str(run_file), "--out", str(svg)],
         "run.h5: is a run file; expected a gyrowave sweep cube"),
        (["plot", "response", str(cube3), "--out", str(svg)],
         "cube3.h5: is a sweep cube; expected a gyrowave run file"),
        (["plot", "power-map", str(cube3), "--out", str(tmp_path / "x.gif")],
         "unknown figure format '.gif'"),
        (["plot", "hydro", str(cube3), "--out", str(svg)], "takes no input file"),
    ]
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"\x00" * 64)
    cases.append((["plot", "power-map", str(junk), "--out", str(svg)],
                  "junk.h5: not a readable HDF5 file"))
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, (argv, err)


@pytest.mark.slow
def test_convergence_figure_converges():
    """Fig. 8: the exprk4 mean power approaches the tight tsit5 one as the step shrinks."""
    fig = plots.convergence(overrides=SHORT, substeps=(2, 3, 12), rtols=(1e-6, 1e-10),
                            solvers=("exprk4", "tsit5"))
    d = fig.gyrowave_data
    ref = d["by_rtol"][1e-10][0]
    errs = [abs(d["by_step"][n][0] / ref - 1) for n in (2, 3, 12)]
    assert errs[2] < errs[0] and errs[2] < 1e-3, errs
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), np.maximum(errs, 1e-16))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hydro", "verification", "convergence", "precession",
                                  "response", "low-frequency", "coupling"])
def test_cli_draws_every_computed_figure(name, tmp_path):
    """Each figure from its command alone (short runs, a small grid for coupling)."""
    out = tmp_path / f"{name}.png"
    extra = []
    if name == "coupling":
        extra = ["--set", "sweep.axes.wave.omega=[3.0, 4.76]",
                 "--set", "sweep.axes.pto.damping=[0.3, 3.0]"]
    sets = [] if name == "hydro" else [a for s in SHORT_SET for a in ("--set", s)]
    assert main(["plot", name, *sets, *extra, "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _labelled(ax, label):
    (line,) = [ln for ln in ax.lines if ln.get_label() == label]
    return line


def _record(path):
    from gyrowave.tuning.record import read

    return read(path)


def _check_bounds(ax, x_bounds=None, y_bounds=None):
    """The dashed axvline / axhline positions are the record's bounds."""
    import matplotlib.transforms as mtrans

    vert, horiz = set(), set()
    for ln in ax.lines:
        if ln.get_linestyle() != "--" or not isinstance(ln.get_transform(),
                                                        mtrans.BlendedGenericTransform):
            continue
        x, y = ln.get_xdata(), ln.get_ydata()
        if x[0] == x[1] and list(y) == [0, 1]:
            vert.add(float(x[0]))
        elif y[0] == y[1] and list(x) == [0, 1]:
            horiz.add(float(y[0]))
    assert vert == set(x_bounds or ())
    assert horiz == set(y_bounds or ())


def test_tune_figure_draws_the_record_on_the_cube(tune_records, cube3):
    from conftest import TUNE_BOUNDS

    rec = _record(tune_records["point"])
    a, h = rec["attrs"], rec["data"]
    fig = plots.tune(tune_records["point"], cube3)
    ax, it = fig.axes[0], fig.axes[1]
    path = _labelled(ax, "start 0")
    np.testing.assert_array_equal(path.get_xdata(), h["history_pto.damping"][:, 0])
    np.testing.assert_array_equal(path.get_ydata(), h["history_flywheel.spin_rpm"][:, 0])
    start = next(ln for ln in ax.lines if ln.get_marker() == "s")
    assert (start.get_xdata()[0], start.get_ydata()[0]) == (path.get_xdata()[0],
                                                            path.get_ydata()[0])
    assert start.get_xdata()[0] == pytest.approx(1.0, rel=1e-12)  # the given start
    star = _labelled(ax, "result")
    assert (star.get_xdata()[0], star.get_ydata()[0]) == (a["pto.damping"],
                                                          a["flywheel.spin_rpm"])
    _check_bounds(ax, TUNE_BOUNDS["pto.damping"], TUNE_BOUNDS["flywheel.spin_rpm"])
    assert ax.get_xscale() == "log"  # damping is tuned in log
    assert ax.get_xlabel() == "PTO damping B_g [N m s]" and ax.get_ylabel() == "spin [rpm]"
    # the map is the cube's slice at the record's ω
    (mesh,) = _meshes(ax)
    expected = gyrowave.open_cube(cube3)["mean_power"].sel({"wave.omega": 4.76}).transpose(
        "flywheel.spin_rpm", "pto.damping").values
    np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(expected.shape),
                                  expected)
    # (b) the objective of every iteration
    line = _labelled(it, "start 0")
    np.testing.assert_array_equal(line.get_xdata(), np.arange(len(h["iteration"])))
    np.testing.assert_array_equal(line.get_ydata(), h["history_objective"][:, 0])
    assert it.get_ylabel() == "mean power [W]"
    # one tuned key drawn: the objective along the path over the cube's line at the result
    fig1 = plots.tune(tune_records["point"], cube3, keys=("pto.damping",))
    ax = fig1.axes[0]
    path = _labelled(ax, "start 0")
    np.testing.assert_array_equal(path.get_xdata(), h["history_pto.damping"][:, 0])
    np.testing.assert_array_equal(path.get_ydata(), h["history_objective"][:, 0])
    spin = 40000.0 if a["flywheel.spin_rpm"] > 30000 else 20000.0  # the nearest cube value
    line = gyrowave.open_cube(cube3)["mean_power"].sel({"wave.omega": 4.76,
                                                        "flywheel.spin_rpm": spin})
    np.testing.assert_array_equal(_labelled(ax, "map").get_ydata(), line.values)
    _check_bounds(ax, TUNE_BOUNDS["pto.damping"])
    # a cube of another case is refused, naming the key
    other = gyrowave.open_cube(cube3)
    other.attrs["config"] = a["config"].replace(**{"wave.amplitude": 0.05}).to_toml()
    with pytest.raises(ConfigError, match="wave.amplitude = 0.05 in the cube but 0.1 in"):
        plots.tune(tune_records["point"], other)


def test_tune_figure_computes_its_map(tune_records):
    """Without a cube the map is swept at the record's case: at the start its cell is the
    objective the tuner measured there (the sweep engine against the tuner's own lane)."""
    h = _record(tune_records["point"])["data"]
    fig = plots.tune(tune_records["point"], overrides=[
        "sweep.axes.pto.damping=[0.1, 1.0, 3.0, 10.0]",
        "sweep.axes.flywheel.spin_rpm=[20000.0, 30000.0, 35000.0, 40000.0]"])
    bg = fig.gyrowave_data["background"]
    assert bg.dims == ("flywheel.spin_rpm", "pto.damping")
    (mesh,) = _meshes(fig.axes[0])
    np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(4, 4), bg.values)
    assert fig.axes[0].get_xscale() == "log"
    assert bg.sel({"pto.damping": 1.0, "flywheel.spin_rpm": 30000.0}).item() == pytest.approx(
        h["history_objective"][0, 0], rel=1e-10)
    with pytest.raises(ConfigError, match="swept over pto.damping, flywheel.spin_rpm only"):
        plots.tune(tune_records["point"], overrides=["sweep.axes.wave.omega=[3.0, 4.0]"])


def test_schedule_draws_the_record(tune_records, cube3, table):
    from conftest import TUNE_BOUNDS

    d = _record(tune_records["schedule"])["data"]
    omega = d["wave.omega"]
    np.testing.assert_array_equal(omega, [3.0, 4.76])
    fig = plots.schedule(tune_records["schedule"])
    for ax, key in zip(fig.axes, TUNE_BOUNDS, strict=False):
        opt = _labelled(ax, "optimum")
        np.testing.assert_array_equal(opt.get_xdata(), omega)
        np.testing.assert_array_equal(opt.get_ydata(), d[key])
        _check_bounds(ax, y_bounds=TUNE_BOUNDS[key])
        assert ax.get_xlabel() == "wave frequency ω [rad/s]"
        assert ax.get_ylabel().endswith(f"[{key_info(key)['unit']}]")
    ax = fig.axes[2]
    np.testing.assert_array_equal(_labelled(ax, "tuned mean power").get_ydata(),
                                  d["mean_power"])
    bound = _labelled(ax, "absorption limit").get_ydata()
    np.testing.assert_array_equal(bound, d["power_bound"])
    # against the linear theory's |F5|^2 / (8 B55) at a = 0.1 m, from the table
    for w, b in zip(omega, bound, strict=True):
        _, b55, amp, _ = (float(v) for v in table.at(w))
        assert b == pytest.approx((0.1 * amp) ** 2 / (8 * b55), rel=1e-9)
    # the cube's best cell: every cell of cube3 lies within the bounds
    best = gyrowave.open_cube(cube3)["mean_power"].max(["pto.damping", "flywheel.spin_rpm"])
    np.testing.assert_array_equal(_labelled(ax, "best cube cell (mean power)").get_ydata(),
                                  best.values)
    assert ax.get_yscale() == "log" and fig.axes[0].get_yscale() == "log"


def test_cli_plots_tune_records_and_refuses_bad_ones(tune_records, cube3, run_file, tmp_path,
                                                     capsys):
    import h5py

    point, sched = str(tune_records["point"]), str(tune_records["schedule"])
    png = tmp_path / "tune.png"
    for argv in (["tune", point, str(cube3)], ["schedule", sched]):
        assert main(["plot", *argv, "--out", str(png)]) == 0
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        png.unlink()
    unfinished = tmp_path / "unfinished.h5"
    unfinished.write_bytes(tune_records["point"].read_bytes())
    with h5py.File(unfinished, "a") as f:
        f.attrs["status"] = "incomplete"
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"\x00" * 64)
    capsys.readouterr()
    cases = [
        (["tune", str(cube3)], "cube3.h5: is a sweep cube; expected a gyrowave tune record"),
        (["schedule", point], "point.h5: is a point tune record (no --per); expected a "
                              "schedule record"),
        (["tune", sched], "schedule.h5: is a schedule record (--per wave.omega); expected a "
                          "point tune record"),
        (["tune", str(tmp_path / "nope.h5")], "nope.h5: no such file; expected a gyrowave "
                                              "tune record"),
        (["schedule", str(junk)], "junk.h5: not a readable HDF5 file"),
        (["tune", str(unfinished)], "unfinished.h5: the tune run that wrote it did not finish"),
        (["power-map", point], "point.h5: is a tune record; expected a gyrowave sweep cube"),
        (["tune", point, str(run_file)], "run.h5: is a run file; expected a gyrowave sweep cube"),
        (["tune", point, str(cube3), str(cube3)], "expected one tune record"),
        (["tune", point, "--set", "sweep.axes.wave.omega=[3.0, 4.0]"],
         "the background is swept over pto.damping, flywheel.spin_rpm only"),
        (["schedule", sched, "--set", "wave.amplitude=0.05"], "takes no --set"),
    ]
    for argv, message in cases:
        assert main(["plot", *argv, "--out", str(png)]) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, (argv, err)
    assert not png.exists()


def test_axis_labels_carry_units():
    from gyrowave.plots import style

    assert style.label("wave.omega") == "wave frequency ω [rad/s]"  # the reader's name
    assert style.label("auv.length") == f"auv.length [{key_info('auv.length')['unit']}]"
    assert key_info("auv.length")["unit"] == "m"


# --- layout: every figure the package draws is readable -----------------------------------

READER_PX = 800  # a notebook cell's width; the README shows figures at ~900 px
MIN_TEXT_PX = 7.0  # the smallest text, at READER_PX, in pixels (its font size)
MAX_ASPECT = 3.0
TOL_PX = 1.0  # boxes touching within a pixel do not overlap


def _drawn_ticklabels(axis):
    """The tick labels the axis draws (those of ticks inside its view), with text."""
    labels = []
    for tick in axis._update_ticks():
        labels += [t for t in (tick.label1, tick.label2) if t.get_visible() and t.get_text()]
    return labels


def _text_boxes(fig, renderer):
    """(name, display bbox, font size [pt]) of every text the figure draws: titles, axis
    labels, offset texts, drawn tick labels, annotations, colorbar labels (colorbars are
    axes) and legends (each legend one box)."""
    boxes = []

    def add(name, artist):
        if not artist.get_visible() or (hasattr(artist, "get_text")
                                         and not artist.get_text().strip()):
            return
        bb = artist.get_window_extent(renderer)
        if bb.width > 0 and bb.height > 0:
            size = (artist.get_fontsize() if hasattr(artist, "get_fontsize")
                    else min(t.get_fontsize() for t in artist.get_texts()))
            boxes.append((name, bb, size))

    for t in fig.texts:  # the suptitle among them
        add(f"figure text {t.get_text()!r}", t)
    for legend in fig.legends:
        add("figure legend", legend)
    for i, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        for t in (ax.title, ax._left_title, ax._right_title):
            add(f"axes {i} title {t.get_text()!r}", t)
        for axis, w in ((ax.xaxis, "x"), (ax.yaxis, "y")) if ax.axison else ():
            add(f"axes {i} {w} label {axis.label.get_text()!r}", axis.label)
            add(f"axes {i} {w} offset text {axis.offsetText.get_text()!r}", axis.offsetText)
            for t in _drawn_ticklabels(axis):
                add(f"axes {i} {w} tick {t.get_text()!r}", t)
        for t in ax.texts:
            add(f"axes {i} text {t.get_text()!r}", t)
        if ax.get_legend() is not None:
            add(f"axes {i} legend", ax.get_legend())
    return boxes


def _is_guide(line) -> bool:
    """An unlabelled axhline / axvline (a reference mark such as 90°, not data)."""
    import matplotlib.transforms as mtrans

    return (line.get_label().startswith("_")
            and isinstance(line.get_transform(), mtrans.BlendedGenericTransform))


def _legend_on_data(fig, renderer):
    """Legends that cover a line's points or segments inside their axes (unlabelled guide
    lines across the whole axes excepted)."""
    found = []
    for i, ax in enumerate(fig.axes):
        legend = ax.get_legend()
        if legend is None or not ax.get_visible():
            continue
        box, frame = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
        for line in ax.lines:
            if not line.get_visible() or _is_guide(line):
                continue
            path = line.get_transform().transform_path(line.get_path())
            v = path.vertices
            inside = ((v[:, 0] > box.x0) & (v[:, 0] < box.x1) & (v[:, 1] > box.y0)
                      & (v[:, 1] < box.y1) & (v[:, 0] >= frame.x0) & (v[:, 0] <= frame.x1)
                      & (v[:, 1] >= frame.y0) & (v[:, 1] <= frame.y1))
            hit = bool(inside.any())
            if not hit and line.get_linestyle() not in ("None", "", " "):
                hit = path.intersects_bbox(box, filled=False)
            if hit:
                found.append(f"axes {i} legend covers the line {line.get_label()!r}")
    return found


def layout_problems(fig) -> list[str]:
    """What makes ``fig`` unreadable: two text boxes that overlap, text outside the figure,
    a legend on a line, a figure wider than 3:1, text under MIN_TEXT_PX at READER_PX wide.
    Drawn with Agg at the notebook's 100 dpi in gyrowave's style (an empty list: none)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from gyrowave.plots import style

    with style.style():
        fig.set_dpi(100)
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        width, height = fig.bbox.width, fig.bbox.height
        problems = []
        if width > MAX_ASPECT * height:
            problems.append(f"figure {width:.0f} x {height:.0f} px is wider than 3:1")
        boxes = _text_boxes(fig, renderer)
        for name, bb, size in boxes:
            if (bb.x0 < -TOL_PX or bb.y0 < -TOL_PX or bb.x1 > width + TOL_PX
                    or bb.y1 > height + TOL_PX):
                problems.append(f"{name} leaves the figure")
        smallest = min(size for _, _, size in boxes)
        px = smallest / 72 * fig.dpi * READER_PX / width
        if px < MIN_TEXT_PX:
            problems.append(f"{smallest:g} pt text is {px:.1f} px high at {READER_PX} px wide"
                            f" ({width / fig.dpi:.1f} in)")
        frames = [(i, ax.bbox) for i, ax in enumerate(fig.axes)
                  if ax.get_visible() and ax.axison]
        for name, bb, _ in boxes:  # a legend or a title over another panel (or colorbar)
            if " legend" in name or " title " in name or name.startswith("figure "):
                own = int(name.split()[1]) if name.startswith("axes ") else None
                for i, frame in frames:
                    if i != own and (min(bb.x1, frame.x1) - max(bb.x0, frame.x0) > TOL_PX
                                     and min(bb.y1, frame.y1) - max(bb.y0, frame.y0) > TOL_PX):
                        problems.append(f"{name} overlaps the frame of axes {i}")
        for k, (n1, b1, _) in enumerate(boxes):
            for n2, b2, _ in boxes[k + 1:]:
                if (min(b1.x1, b2.x1) - max(b1.x0, b2.x0) > TOL_PX
                        and min(b1.y1, b2.y1) - max(b1.y0, b2.y0) > TOL_PX):
                    problems.append(f"{n1} overlaps {n2}")
        return problems + _legend_on_data(fig, renderer)


def test_layout_check_finds_what_it_looks_for():
    """The checker itself: each defect it names, on a figure made to have it."""
    from gyrowave.plots import style

    fig, axes = style.figure(1, 2, width=4.0, height=3.0)
    assert layout_problems(fig) == []
    axes[0, 0].set_title("a title far too long for its panel, running over the next one")
    axes[0, 1].set_title("the next one", loc="left")
    axes[0, 0].plot([0, 1], [0, 1], label="diagonal")
    axes[0, 0].legend(loc="center")
    problems = layout_problems(fig)
    assert any("overlaps" in p and "the next one" in p for p in problems), problems
    assert any("legend covers the line 'diagonal'" in p for p in problems), problems
    fig, axes = style.figure(1, 2, width=6.0, height=3.0)
    axes[0, 0].plot([0, 1], [0, 1], label="a line with a label long enough to reach over")
    axes[0, 0].legend(loc="center left", bbox_to_anchor=(0.9, 0.5)).set_in_layout(False)
    assert any("legend overlaps the frame of axes 1" in p for p in layout_problems(fig))
    fig, _ = style.figure(1, 1, width=3.0, height=2.0)
    fig.suptitle("a suptitle that is much wider than the little figure it names")
    assert any("leaves the figure" in p for p in layout_problems(fig))
    fig, _ = style.figure(1, 6, width=19.0, height=3.5)
    problems = layout_problems(fig)
    assert any("wider than 3:1" in p for p in problems), problems
    assert any("px high at 800 px wide" in p for p in problems), problems


@pytest.fixture(scope="module")
def reading_cubes():
    """Every reading swept on one small grid (3 x 3 cells, short runs, 40 000 rpm)."""
    grid = {"wave.omega": [3.0, 4.0, 4.76], "pto.damping": {"start": 0.3, "stop": 3.0,
                                                              "num": 3, "spacing": "log"}}
    return {c: gyrowave.sweep(None, grid, overrides={**SHORT, "simulation.coupling": c,
                                                     "flywheel.spin_rpm": 40000.0},
                              progress=False)
            for c in key_info("simulation.coupling")["choices"]}


def _power_matrices(tmp_path):
    """PM.h5 of a 5 Hs x 7 Tp x 3 seed cube written from known arrays (a bin with a failed
    seed, one without an ok seed), alone and with the example site."""
    from test_power_matrix import write_cube

    from gyrowave.study.power_matrix import power_matrix

    hs = np.array([0.025, 0.075, 0.125, 0.175, 0.225])
    tp = np.array([1.625, 1.875, 2.125, 2.375, 2.625, 2.875, 3.125]) / 0.90365
    p = (hs[:, None, None] ** 2 * 8.0 / tp[None, :, None] ** 2
         * np.array([0.98, 1.0, 1.02])[None, None, :])
    status = np.zeros(p.shape, np.int8)
    status[4, 0, :] = 5
    status[3, 0, 1] = 1
    cube = write_cube(tmp_path / "pm_cube.h5", [("wave.significant_height", hs),
                                               ("wave.peak_period", tp),
                                               ("wave.seed", [1, 2, 3])],
                      {"mean_power": p, "status": status})
    out = []
    for name, scatter in (("pm_alone.h5", None), ("pm_site.h5", "example")):
        out.append(power_matrix(cube, scatter=scatter).to_hdf5(tmp_path / name))
    return out


def _ceiling_record():
    """A ceiling record of the documented curve's shape (3 frequencies x 12 amplitudes),
    its values made up (the layout is what is tested; tests/test_ceiling.py the numbers)."""
    from gyrowave.config import load_config
    from gyrowave.study import ceiling as ce

    amps = np.asarray(ce.DEFAULT_AMPLITUDES)
    fall = np.minimum(1.0, (0.002 / amps) ** 0.6)
    share = np.stack([fall * f for f in (0.6, 1.0, 1.0)])
    words = np.where(share >= ce.LINEAR_SHARE, "none", "precession amplitude").astype(object)
    words[:, -1] = ["gimbal range", "spin bound, gimbal range", "hull angle"]
    shape = share.shape
    data = {"share": share, "linear_share": np.minimum(1.0, share * 1.1),
            "precession_excursion": np.minimum(1.5, 0.25 * amps / 0.001 + 0 * share),
            "flywheel.spin_rpm": np.minimum(40000, 5000 * (amps / 0.001) ** 0.4 + 0 * share),
            "pto.damping": 0.005 * (amps / 0.001) ** 0.8 + 0 * share,
            "pto.restoring_coefficient": np.full(shape, 0.05), "saturated_by": words,
            "trustworthy": np.ones(shape, bool), "limits_met": np.ones(shape, bool),
            "outside_model": np.zeros(shape, bool)}
    data["limits_met"][1, 3] = False
    return ce.CeilingResult(omegas=np.asarray(ce.DEFAULT_OMEGAS), amplitudes=amps, data=data,
                            config=load_config(), tuned=dict(ce.DEFAULT_BOUNDS),
                            gimbal_range=ce.GIMBAL_RANGE)


def _eight_spins(cube3):
    """cube3 on the paper grid's eight spins (nearest values repeated): its panel count."""
    ds = gyrowave.open_cube(cube3)
    return ds.reindex({"flywheel.spin_rpm": np.linspace(5000.0, 40000.0, 8)},
                      method="nearest")


def _figures(name, request):
    """The figures of CLI figure ``name`` drawn as the README, the demo and the notebooks
    draw them, on the test fixtures' small inputs."""
    get = request.getfixturevalue
    if name == "hydro":
        return [plots.hydro()]
    if name == "verification":
        return [plots.verification(overrides=SHORT, omegas=[2.0, 4.76, 7.0])]
    if name == "convergence":
        return [plots.convergence(overrides=SHORT, substeps=(2, 3, 12), rtols=(1e-6, 1e-10),
                                  solvers=("exprk4", "tsit5"))]
    if name == "precession":
        return [plots.precession(overrides=SHORT, spins=[10000.0, 20000.0, 30000.0])]
    if name == "response":
        run = get("run_file")
        three = {style_name: run for style_name in ("energy-consistent", "published (eq. 9)",
                                                    "literal reading of eq. 9")}
        return [plots.response([run]), plots.response(three), plots.response(overrides=SHORT)]
    if name == "power-map":
        cube3 = get("cube3")
        one = gyrowave.open_cube(cube3).isel({"flywheel.spin_rpm": 1}, drop=True)
        four = _eight_spins(cube3).isel({"flywheel.spin_rpm": [0, 2, 5, 7]})  # a spare slot
        return [plots.power_map(cube3), plots.power_map(one, "rms_power"),
                plots.power_map(_eight_spins(cube3)), plots.power_map(four)]
    if name == "low-frequency":
        return [plots.low_frequency(overrides=SHORT, dampings=(0.1, 1.0),
                                    spectrum_dampings=[0.1, 1.0, 3.0])]
    if name == "coupling":
        return [plots.coupling(get("reading_cubes"))]
    if name == "tune":
        records = get("tune_records")
        return [plots.tune(records["point"], get("cube3")),
                plots.tune(records["point"], get("cube3"), keys=("pto.damping",))]
    if name == "schedule":
        return [plots.schedule(get("tune_records")["schedule"])]
    if name == "power-matrix":
        return [plots.power_matrix(p) for p in _power_matrices(get("tmp_path"))]
    if name == "ceiling":
        return [plots.ceiling(_ceiling_record())]
    raise AssertionError(f"no layout case for the figure {name!r}: add one")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow)
                                  if n == "convergence" else n for n in plots.FIGURES])
def test_every_figure_is_readable(name, request):
    """No two text boxes overlap, no text leaves the figure, no legend sits on a line, no
    figure is wider than 3:1, and its smallest text is >= 7 px at a notebook's 800 px."""
    for fig in _figures(name, request):
        problems = layout_problems(fig)
        assert problems == [], f"{name}: " + "\n".join(problems)


def test_an_axis_is_log_when_positive_and_over_a_decade_or_log_spaced(cube3):
    from gyrowave.plots import style

    assert style.is_log_axis([0.3, 1.0, 3.0, 10.0])  # a list over a decade: log
    assert style.is_log_axis(np.geomspace(0.3, 2.5, 4))  # log-spaced within a decade: log
    assert not style.is_log_axis(np.linspace(0.88, 5.7, 50))  # 6.5x, evenly spaced
    assert not style.is_log_axis([5000.0, 40000.0, 20000.0])  # 8x
    assert not style.is_log_axis([-1.0, 1.0, 30.0])  # not positive
    assert style.is_log_axis([1.0, 2.0], "log") and not style.is_log_axis([0.1, 10.0], "linear")
    # a cube whose damping is the list [0.3, 1, 3, 10]: the map's y axis is log, ticked at
    # the values, and each cell spans from the geometric midpoints to its neighbours
    ds = gyrowave.open_cube(cube3)
    ds = ds.reindex({"pto.damping": [0.3, 1.0, 3.0, 10.0]}, method="nearest")
    ds = ds.assign_coords({"pto.damping": [0.3, 1.0, 3.0, 10.0]})
    fig = plots.power_map(ds)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log" and ax.get_xscale() == "linear"
    np.testing.assert_allclose(ax.get_yticks(), [0.3, 1.0, 3.0, 10.0])
    assert [t.get_text() for t in ax.get_yticklabels()] == ["0.3", "1", "3", "10"]
    (mesh,) = _meshes(ax)
    edges = mesh.get_coordinates()[:, 0, 1]
    np.testing.assert_allclose(edges[1:-1], np.sqrt([0.3 * 1.0, 1.0 * 3.0, 3.0 * 10.0]))
    assert layout_problems(fig) == []


def test_coupling_scales_created_energy_from_zero(reading_cubes):
    """The created-energy panels share one colour scale from zero to the largest share; a
    reading within 10x the largest integration error is titled as creating none."""
    fig = plots.coupling(reading_cubes, note="a note on the grid")
    assert "a note on the grid" in fig._suptitle.get_text()
    assert "3 ω × 3 B_g cells" in fig._suptitle.get_text()
    panels = {ax.get_title("left").split("\n")[0]: ax for ax in fig.axes
              if "\ncreated:" in ax.get_title("left")}
    assert set(panels) == {"published (eq. 9)", "literal reading of eq. 9"}
    pub = reading_cubes["published"]["energy_residual"].values
    lit = reading_cubes["literal"]["energy_residual"].values
    norms = [_meshes(ax)[0].norm for ax in panels.values()]
    for norm in norms:
        assert (norm.vmin, norm.vmax) == (min(0.0, pub.min(), lit.min()),
                                          max(pub.max(), lit.max()))
    # the literal coupling works no energy: its residual is the solver's integration error
    err = np.abs(reading_cubes["literal"]["integration_error"].values).max()
    assert np.abs(lit).max() <= 10 * err
    assert panels["literal reading of eq. 9"].get_title("left").endswith(
        f"created: none (≤ {np.abs(lit).max():.0e}, round-off)")
    assert f"up to {np.abs(pub).max():.2g}" in panels["published (eq. 9)"].get_title("left")
    # the panels' best cells are the cubes' maxima
    for k, name in enumerate(reading_cubes):
        best = float(reading_cubes[name]["mean_power"].max())
        assert fig.axes[k].get_title("left").endswith(f"best cell {best:.3g} W")
