"""The mission budget (gyrowave.budget, `gyrowave mission`): the paper's Delphin2 numbers to
the digits it gives, each formula against an independent statement of it (energy
conservation, the angular momentum), the [mission] keys' errors, the power's three sources,
MISSION.json, and gyrowave's own powers beside the paper's as docs/theory.md §10 states them.

The arithmetic tests need no JAX; the --from tests share one short simulate (SHORT_RUN) and
the suite's session fixtures (cube3, tune_records).
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import SHORT_RUN, write_cube

from gyrowave.budget import LOSSLESS_KIND, NET_KIND, POWER_KIND, UNITS, budget
from gyrowave.config import ConfigError, MissionConfig, load_mission, mission_keys

ROOT = Path(__file__).resolve().parents[1]
I_YY = 0.004  # flywheel.spin_inertia default [kg m^2]

# ---- the paper, section V (as printed) -------------------------------------------------------
# "30 Ah, 21.6 V (nominal), 10kg ... providing approximately 8 hours of use ... the batteries
#  providing 3.75A continuously (30Ah), a power output of 81W or specific power of 8.1W/kg"
PAPER_CURRENT_A = "3.75"
PAPER_OPERATING_W = "81"
PAPER_VEHICLE_W_PER_KG = "8.1"
# "based on the predicted 5-10W recharge potential, assuming the total gyroscopic system is
#  ~3kg, the system has a specific power of 1.67-3.33 W/kg ... 8 to 16 times the operation
#  time is required for complete recharge"
PAPER_POWERS_W = (5.0, 10.0)
PAPER_SPECIFIC = ("1.67", "3.33")
PAPER_TIMES = ("16", "8")  # whole numbers: 81/5 = 16.2, 81/10 = 8.1

# ---- docs/theory.md §10 and README "Mission": gyrowave's powers beside the paper's --------
# the powers are README's, pinned by tests/test_documented_numbers.py (checked below)
DOC_ROWS = {  # power [W] (as printed): (spin [rpm], recharge ratio, W/kg, flywheel [J])
    "10": (30000.0, "8.1", "3.33", "19 739"),
    "5": (30000.0, "16.2", "1.67", "19 739"),
    "5.24": (40000.0, "15.5", "1.75", "35 092"),  # 5.23 W (1.74 W/kg) over [100, 200] s
    "1.30": (30000.0, "62.3", "0.433", "19 739"),
}
DOC_PAPER_ENERGY_WH = "648"
DOC_BATTERY_WH_PER_KG = "64.8"
DOC_FLYWHEEL_SHARE = "0.85"  # % of the usable battery energy at 30 000 rpm


def close(value: float, printed: str) -> bool:
    """``value`` equals ``printed`` to the printed digits (half a unit of the last)."""
    text = printed.replace(" ", "")
    decimals = len(text.split(".")[1]) if "." in text else 0
    return abs(value - float(text)) <= 0.5 * 10.0 ** -decimals * (1 + 1e-9)


def delphin(power: float, rpm: float = 30000.0, **keys) -> dict:
    return budget(load_mission(None, {f"mission.{k}": v for k, v in keys.items()}), power,
                  rpm, I_YY)


# ---- the paper's Delphin2 discussion ---------------------------------------------------------

def test_defaults_are_the_papers_delphin2_example():
    m = load_mission()
    assert (m.battery_ah, m.battery_voltage, m.battery_mass, m.operation_time,
            m.harvester_mass, m.usable_fraction, m.hotel_load) == (30.0, 21.6, 10.0, 8.0,
                                                                   3.0, 1.0, 0.0)
    assert m.battery_capacity is None and m.harvested_power is None
    assert "Delphin2" in MissionConfig.__doc__


def test_operating_power_is_the_papers_current_times_voltage():
    """81 W is 30 Ah / 8 h = 3.75 A times 21.6 V; 8.1 W/kg over the 10 kg battery."""
    b = delphin(10.0)
    current = 30.0 / 8.0  # [A], the paper's route
    assert close(current, PAPER_CURRENT_A)
    assert b["operating_power"] == pytest.approx(current * 21.6, rel=1e-15)
    assert close(b["operating_power"], PAPER_OPERATING_W)
    assert close(b["vehicle_specific_power"], PAPER_VEHICLE_W_PER_KG)
    assert close(b["battery_energy"], DOC_PAPER_ENERGY_WH)
    assert close(b["battery_specific_energy"], DOC_BATTERY_WH_PER_KG)


@pytest.mark.parametrize("power, specific, times", list(zip(PAPER_POWERS_W, PAPER_SPECIFIC,
                                                             PAPER_TIMES)))
def test_specific_power_and_the_papers_8_to_16_times(power, specific, times):
    """1.67-3.33 W/kg for 3 kg; "8 to 16 times" is P_operating / P_harvested (16.2 and 8.1,
    written as whole numbers), which is the recharge time over the operation time."""
    b = delphin(power)
    assert close(b["specific_power"], specific)
    assert b["recharge_ratio"] == pytest.approx(81.0 / power, rel=1e-12)
    assert round(b["recharge_ratio"]) == int(times)  # 16.2 -> 16, 8.1 -> 8


# ---- each formula, checked independently -----------------------------------------------------

@pytest.mark.parametrize("power, hotel, duty", [(10.0, 0.0, 0.5), (5.24, 2.0, 0.3),
                                                (1.3, 0.5, 0.9), (30.0, 10.0, 0.25)])
def test_energy_conservation(power, hotel, duty):
    b = delphin(power, hotel_load=hotel, duty_cycle=duty, usable_fraction=0.8)
    e = 0.8 * 648.0  # [Wh] usable
    assert b["usable_energy"] == pytest.approx(e, rel=1e-15)
    # recharging at P - h refills the usable energy in recharge_time
    assert b["recharge_time"] * (power - hotel) == pytest.approx(e, rel=1e-12)
    # the usable energy lasts the operation time at the operating power
    assert b["operating_power"] * b["operation_time"] == pytest.approx(e, rel=1e-12)
    # over the endurance: drawn in work and while harvesting, minus harvested = E
    t = b["endurance"]
    drawn = (1 - duty) * t * b["operating_power"] + duty * t * hotel
    assert drawn - duty * t * power == pytest.approx(e, rel=1e-12)
    assert b["work_time"] == pytest.approx((1 - duty) * t, rel=1e-15)
    assert b["mission_extension"] * b["operation_time"] == pytest.approx(b["work_time"],
                                                                          rel=1e-12)
    # harvesting during the work: P_op - P drains E over continuous_extension x t_op
    tc = b["continuous_extension"] * b["operation_time"]
    assert tc * (b["operating_power"] - power) == pytest.approx(e, rel=1e-12)
    # at the harvest share needed the cycle's harvest equals its draw
    d = b["harvest_share_needed"]
    assert (1 - d) * b["operating_power"] == pytest.approx(d * (power - hotel), rel=1e-12)
    assert delphin(power, hotel_load=hotel, duty_cycle=min(0.999, d * 1.001),
                   usable_fraction=0.8)["mission_extension"] == math.inf


def test_unlimited_and_never():
    b = delphin(5.0, hotel_load=10.0)
    assert b["recharge_time"] == b["recharge_ratio"] == b["harvest_share_needed"] == math.inf
    assert b["mission_extension"] < 1  # harvesting time costs hotel load and gives less
    assert delphin(100.0)["continuous_extension"] == math.inf
    assert delphin(10.0, duty_cycle=0.0)["mission_extension"] == 1.0


def test_flywheel_energy_is_h_squared_over_two_i():
    """1/2 I psi_dot^2 against H^2 / (2 I) with the momenta docs/theory.md §3 gives
    (12.566 N m s at 30 000 rpm, 16.755 at 40 000), to their printed digits."""
    for rpm, h in ((30000.0, "12.566"), (40000.0, "16.755")):
        e = delphin(5.0, rpm)["flywheel_energy"]
        h_lo, h_hi = float(h) - 5e-4, float(h) + 5e-4
        assert h_lo**2 / (2 * I_YY) <= e <= h_hi**2 / (2 * I_YY)
    share = delphin(5.0)["flywheel_share"]
    assert close(100 * share, DOC_FLYWHEEL_SHARE)
    assert share == pytest.approx(delphin(5.0)["flywheel_energy"] / (648.0 * 3600.0))


def test_capacity_and_ah_times_voltage_agree():
    a = delphin(7.0)
    b = delphin(7.0, battery_capacity=648.0)
    assert a == b
    assert delphin(7.0, battery_ah=15.0)["battery_energy"] == pytest.approx(15.0 * 21.6)


# ---- bad input -------------------------------------------------------------------------------

@pytest.mark.parametrize("keys, words", [
    ({"mission.usable_fracton": 0.5}, ["unknown mission key 'mission.usable_fracton'",
                                       "mission.usable_fraction"]),
    ({"mission.usable_fraction": 1.5}, ["mission.usable_fraction", "> 0 and <= 1"]),
    ({"mission.usable_fraction": 0.0}, ["mission.usable_fraction", "> 0 and <= 1"]),
    ({"mission.duty_cycle": 1.0}, ["mission.duty_cycle", ">= 0 and < 1"]),
    ({"mission.battery_mass": -1.0}, ["mission.battery_mass", "> 0 kg"]),
    ({"mission.hotel_load": "ten"}, ["mission.hotel_load", "expected a number"]),
    ({"mission.harvested_power": math.nan}, ["mission.harvested_power", "not a finite"]),
    ({"mission.operation_time": 0.0}, ["mission.operation_time", "> 0 h"]),
    ({"mission.battery_capacity": 500.0, "mission.battery_ah": 20.0},
     ["mission.battery_capacity and mission.battery_ah are both given"]),
    ({"mission.battery_capacity": 500.0, "mission.battery_voltage": 20.0},
     ["mission.battery_capacity and mission.battery_voltage"]),
    ({"wave.omega": 4.0}, ["unknown mission key 'wave.omega'"]),
])
def test_bad_keys_name_the_key_and_the_range(keys, words):
    with pytest.raises(ConfigError) as e:
        load_mission(None, keys)
    for w in words:
        assert w in str(e.value)


def test_battery_layers():
    """A file's capacity is replaced by Ah on the command line, which then needs a voltage;
    a file's Ah x V is replaced by a capacity."""
    with pytest.raises(ConfigError, match="mission.battery_voltage is not given"):
        load_mission({"battery_capacity": 500.0}, {"mission.battery_ah": 20.0})
    m = load_mission({"battery_capacity": 500.0},
                     {"mission.battery_ah": 20.0, "mission.battery_voltage": 12.0})
    assert (m.battery_capacity, m.battery_ah, m.battery_voltage) == (None, 20.0, 12.0)
    m = load_mission({"battery_ah": 20.0}, {"mission.battery_capacity": 100.0})
    assert (m.battery_capacity, m.battery_ah, m.battery_voltage) == (100.0, None, None)


def test_mission_section_in_a_config_file(tmp_path):
    """[mission] in CONFIG: read by mission, skipped by the model's config."""
    import gyrowave
    from gyrowave.config import load_config

    path = tmp_path / "m.toml"
    path.write_text("[mission]\nharvested_power = 10.0\nhotel_load = 2.0\n"
                    "[flywheel]\nspin_rpm = 40000.0\n")
    assert load_config(path).flywheel.spin_rpm == 40000.0
    r = gyrowave.mission(path)
    assert r.values["charging_power"] == 8.0 and r.values["spin_rpm"] == 40000.0
    assert r.source["kind"] == "given"
    path.write_text("[mission]\nbattery_voltag = 12.0\n")
    with pytest.raises(ConfigError, match="did you mean 'mission.battery_voltage'"):
        gyrowave.mission(path)


def test_no_jax_at_import_and_for_a_given_power():
    code = ("import sys, gyrowave; m = gyrowave.mission(overrides=["
            "'mission.harvested_power=10']); assert m.recharge_ratio == 81 / 10; "
            "assert 'jax' not in sys.modules, 'jax imported'; import gyrowave.budget; "
            "assert gyrowave.mission is gyrowave.budget.mission, 'shadowed'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_config_reference_lists_every_mission_key():
    text = (ROOT / "docs" / "config-reference.md").read_text()
    for key in mission_keys():
        assert f"| `{key}` |" in text, key


# ---- the command and MISSION.json ------------------------------------------------------------

def test_cli_given_power_writes_mission_json(tmp_path, capsys):
    from gyrowave.cli import main

    out = tmp_path / "mission.json"
    assert main(["mission", "--set", "mission.harvested_power=10", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "81 W" in printed and "8.1 x" in printed and "3.333 W/kg" in printed
    assert "19739 J" in printed and POWER_KIND in printed
    d = json.loads(out.read_text())
    assert d["power_kind"] == POWER_KIND == "harvested power as given (mission.harvested_power)"
    for key in ("operating_power", "recharge_time", "recharge_ratio", "specific_power",
                "vehicle_specific_power", "flywheel_energy", "mission_extension"):
        assert key in d and key in d["units"], key
    assert d["units"] == {k: UNITS[k] for k in d["units"]}
    assert set(d["units"]) == set(UNITS)
    assert (d["units"]["operating_power"], d["units"]["recharge_time"],
            d["units"]["flywheel_energy"], d["units"]["specific_power"]) == (
        "W", "h", "J", "W/kg")
    assert d["operating_power"] == 81.0 and d["recharge_time"] == pytest.approx(64.8)
    assert d["source"]["kind"] == "given" and "[flywheel]" in d["source"]["config"]
    assert d["mission"]["battery_ah"] == 30.0 and d["mission_units"]["battery_ah"] == "Ah"
    # refused before any work: an existing --out, a bad key (exit 2, one line)
    assert main(["mission", "--set", "mission.harvested_power=10", "--out", str(out)]) == 2
    assert main(["mission", "--set", "mission.usable_fraction=2"]) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "mission.usable_fraction = 2.0 is out of range" in err


def test_cli_never_is_null_in_json(tmp_path):
    from gyrowave.cli import main

    out = tmp_path / "m.json"
    assert main(["mission", "--set", "mission.harvested_power=5", "--set",
                 "mission.hotel_load=10", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["recharge_time"] is None and d["charging_power"] == -5.0


# ---- the power from a file or simulated ------------------------------------------------------

@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    import gyrowave

    r = gyrowave.simulate(None, SHORT_RUN)
    path = tmp_path_factory.mktemp("mission") / "run.h5"
    r.to_hdf5(path)
    return r, path


def test_from_a_run_file_and_simulated(short_run, tmp_path, capsys):
    import gyrowave
    from gyrowave.cli import main

    r, path = short_run
    p = float(r.summary["mean_power"])
    out = tmp_path / "m.json"
    assert main(["mission", "--from", str(path), "--set", "mission.hotel_load=0.1",
                 "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["harvested_power"] == p and d["source"]["kind"] == "run"
    # a run file holds the net power (= the gross mean power: no loss configured)
    assert d["power_kind"] == LOSSLESS_KIND and p == float(r.summary["net_power"])
    assert d["source"]["power_metric"] == "net_power"
    assert d["source"]["file"] == str(path)
    assert d["recharge_time"] * (p - 0.1) == pytest.approx(648.0, rel=1e-12)
    cfg = tmp_path / "c.toml"
    cfg.write_text("[mission]\nhotel_load = 0.2\n[wave]\nomega = 3.0\n")
    assert main(["mission", str(cfg), "--from", str(path)]) == 0
    printed = capsys.readouterr()
    assert "[wave] of" in printed.err and "are not read" in printed.err
    assert f"{p:.4g} W" in printed.out
    simulated = gyrowave.mission(None, SHORT_RUN)  # the same case, simulated again
    assert simulated.source["kind"] == "simulated"
    assert simulated.values["harvested_power"] == p
    with pytest.raises(ConfigError, match="only mission"):
        gyrowave.mission(None, ["wave.omega=4.2"], source=path)
    with pytest.raises(ConfigError, match="mission.harvested_power and --from"):
        gyrowave.mission(None, ["mission.harvested_power=3"], source=path)


def test_from_a_cube_uses_its_best_ok_cell(cube3):
    import numpy as np

    import gyrowave

    ds = gyrowave.open_cube(cube3)
    power = ds["mean_power"].where(ds["status"] == 0)
    best = power.where(power == power.max(), drop=True)
    m = gyrowave.mission(None, None, source=cube3)
    assert m.values["harvested_power"] == float(power.max())
    at = m.source["cell"]
    assert at == {k: float(best[k].values[0]) for k in ds["mean_power"].dims}
    assert m.values["spin_rpm"] == at["flywheel.spin_rpm"]
    assert float(ds["mean_power"].values[tuple(m.source["cell_index"])]) == float(power.max())
    assert int(np.sum(ds["status"].values == 0)) == m.source["cells_ok"]
    assert "best cell of status OK" in m.table()
    assert m.source["units"] == {"wave.omega": "rad/s", "pto.damping": "N m s",
                                 "flywheel.spin_rpm": "rpm"}


def test_from_tune_and_schedule_records(tune_records):
    import numpy as np

    import gyrowave
    from gyrowave.tuning import record as tuner_record

    point = gyrowave.mission(source=tune_records["point"])
    rec = tuner_record.read(tune_records["point"])["attrs"]
    assert point.source["kind"] == "tune"
    # tuned for the gross power, every loss off: the net power is the gross, exactly
    assert point.power_kind == LOSSLESS_KIND
    assert point.values["harvested_power"] == float(rec["mean_power"])
    assert point.values["spin_rpm"] == float(rec["flywheel.spin_rpm"])
    sched = gyrowave.mission(source=tune_records["schedule"])
    data = tuner_record.read(tune_records["schedule"])["data"]
    best = int(np.nanargmax(data["mean_power"]))
    assert sched.source["kind"] == "schedule" and sched.source["best_index"] == best
    assert sched.values["harvested_power"] == float(data["mean_power"][best])
    assert len(sched.schedule) == len(data["wave.omega"])
    for i, row in enumerate(sched.schedule):
        assert row["wave.omega"] == float(data["wave.omega"][i])
        assert row["harvested_power"] == float(data["mean_power"][i])
        assert row["spin_rpm"] == float(data["flywheel.spin_rpm"][i])
    d = sched.to_dict()
    assert len(d["schedule"]) == len(sched.schedule)
    assert d["schedule_units"]["wave.omega"] == "rad/s"
    assert d["schedule_units"]["flywheel.spin_rpm"] == "rpm"
    assert d["schedule_units"]["recharge_time"] == "h"
    assert set(d["schedule"][0]) <= set(d["schedule_units"])


# ---- with losses: net power, the best cell by net power, a power matrix ---------------------

# illustrative losses that leave the motion (and the compiled program) as the lossless one's:
# a generator efficiency and the spin motor's bearing and windage (no friction, eta_m = 1)
LOSSES = {"pto.efficiency": 0.9, "flywheel.bearing_torque": 2e-4, "flywheel.windage": 5e-11}


def test_a_lossy_run_and_cube_are_budgeted_on_net_power(short_run, tmp_path):
    """A run with losses: the net power (electrical less the spin motor's), said so, beside
    the gross. A cube with losses: its best cell by net power, which the windage moves off
    the gross best (40 000 rpm); the sweep's summary picks the same cell."""
    import numpy as np

    import gyrowave
    from gyrowave.study.sweeper import summarize, summary_line

    r0, _ = short_run
    r = gyrowave.simulate(None, {**SHORT_RUN, **LOSSES})  # the same compiled program
    assert r.summary["mean_power"] == r0.summary["mean_power"]  # the motion is unchanged
    r.to_hdf5(tmp_path / "lossy.h5")
    m = gyrowave.mission(source=tmp_path / "lossy.h5")
    net, gross = float(r.summary["net_power"]), float(r.summary["mean_power"])
    w = 30000.0 * math.pi / 30
    assert net == pytest.approx(0.9 * gross - (2e-4 + 5e-11 * w**2) * w, rel=1e-12)
    assert m.power_kind == NET_KIND and m.values["harvested_power"] == net
    assert f"net power {net:.4g} W (gross {gross:.4g} W)" in m.source["description"]
    cube = tmp_path / "lossy_cube.h5"
    gyrowave.sweep(axes={"wave.omega": [3.0, 4.76], "pto.damping": {
        "start": 0.3, "stop": 3.0, "num": 3, "spacing": "log"},
        "flywheel.spin_rpm": [20000.0, 40000.0]}, out=cube,
        overrides={**SHORT_RUN, **LOSSES}, progress=False)  # cube3's cells, with losses
    ds = gyrowave.open_cube(cube)
    ok = ds["status"].values == 0
    netp = np.where(ok, ds["net_power"].values, np.nan)
    grossp = np.where(ok, ds["mean_power"].values, np.nan)
    i, j = (np.unravel_index(int(np.nanargmax(a)), a.shape) for a in (netp, grossp))
    assert i != j  # the windage makes the gross best cell a poorer net one
    m = gyrowave.mission(source=cube)
    assert tuple(m.source["cell_index"]) == i and m.power_kind == NET_KIND
    assert m.values["harvested_power"] == netp[i] and m.source["power_metric"] == "net_power"
    s = summarize(cube)
    assert s["best"]["by"] == "net_power" and s["best"]["net_power"] == netp[i]
    assert s["best"]["mean_power"] == grossp[i]
    assert f"best net power {netp[i]:.4g} W" in summary_line(s, cube)
    assert "highest net_power" in gyrowave.summary(cube).title


SEA_CONFIG = ('[wave]\nspectrum = "jonswap"\ngamma = 3.3\nsignificant_height = 0.1\n'
              'energy_period = 2.0\n[simulation]\nradiation = "state-space"\n')


def _pm_cube(path, config, losses=True):
    """A power-matrix cube from known arrays (Hs x Te x 2 seeds; tests/conftest.py's
    write_cube): gross and net power, every cell ok."""
    import numpy as np

    axes = [("wave.significant_height", [0.1, 0.2]), ("wave.energy_period", [1.5, 2.5]),
            ("wave.seed", [1.0, 2.0])]
    gross = np.array([[[0.1, 0.3], [0.2, 0.4]], [[0.5, 0.7], [0.6, 0.8]]])
    net = gross * np.array([[[0.5]], [[0.1]]]) - 0.01 if losses else gross + 0.0
    # (with losses the larger sea loses more here)
    write_cube(path, axes, {"mean_power": gross, "net_power": net,
                            "status": np.zeros(gross.shape, np.int8)}, config)
    return gross, net


def test_from_a_power_matrix_its_largest_bin_or_its_site(tmp_path, capsys):
    """--from PM.h5: without a site the largest bin of the net power's mean over seeds (not
    the gross's), with a site the site's net mean power; the budget says which."""
    from gyrowave.cli import main
    from gyrowave.study import power_matrix as pmx
    from gyrowave.study.scatter import write_scatter

    lossy = SEA_CONFIG + '[pto]\nefficiency = 0.9\n'
    gross, net = _pm_cube(tmp_path / "c.h5", lossy)
    pmx.power_matrix(tmp_path / "c.h5").to_hdf5(tmp_path / "pm.h5")
    out = tmp_path / "m.json"
    assert main(["mission", "--from", str(tmp_path / "pm.h5"), "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    mean_net = net.mean(-1)  # Hs 0.1 m, Te 2.5 s: 0.14 W net (gross 0.3 W; Hs 0.2 has 0.7)
    assert d["harvested_power"] == pytest.approx(mean_net[0, 1], rel=1e-15)
    assert d["source"]["sea_state"] == {"wave.significant_height": 0.1,
                                        "wave.energy_period": 2.5}
    assert d["power_kind"] == NET_KIND and d["source"]["power_metric"] == "net_power"
    assert d["source"]["seeds"] == 2 and "largest bin" in d["source"]["description"]
    write_scatter(tmp_path / "s.csv", [0.05, 0.15, 0.25], [1.0, 2.0, 3.0],
                  [[0.1, 0.2], [0.3, 0.4]])
    pm = pmx.power_matrix(tmp_path / "c.h5", scatter=tmp_path / "s.csv")
    pm.to_hdf5(tmp_path / "site.h5")
    occ = [[0.1, 0.2], [0.3, 0.4]]
    want = sum(mean_net[i, j] * occ[i][j] for i in range(2) for j in range(2))
    assert float(pm.site.net_power) == pytest.approx(want, rel=1e-14)
    assert any(f"site net power {want:.4g} W" in ln for ln in pm.lines())
    m = __import__("gyrowave").mission(source=tmp_path / "site.h5")
    assert m.values["harvested_power"] == pytest.approx(want, rel=1e-14)
    assert m.source["site"] is True and m.power_kind == NET_KIND
    assert f"gross {float(pm.site.mean_power):.4g} W" in m.source["description"]
    # the same matrix without losses in its config: net = gross, said so
    _pm_cube(tmp_path / "c0.h5", SEA_CONFIG, losses=False)
    pmx.power_matrix(tmp_path / "c0.h5").to_hdf5(tmp_path / "pm0.h5")
    assert __import__("gyrowave").mission(source=tmp_path / "pm0.h5").power_kind == \
        LOSSLESS_KIND


# ---- the documents ---------------------------------------------------------------------------

def test_documented_powers_are_the_pinned_ones():
    """The 5.24 W and 1.30 W of the mission rows are README's, which
    tests/test_documented_numbers.py checks against the model."""
    pinned = (ROOT / "tests" / "test_documented_numbers.py").read_text()
    assert 'BEST_MEAN_POWER_W = "5.24"' in pinned
    assert 'HEADLINE_MEAN_W = "1.30"' in pinned
    assert '40000' in re.search(r"BEST_CELL = \{.*\}", pinned).group(0)


@pytest.mark.parametrize("power", list(DOC_ROWS))
def test_theory_table_and_readme(power):
    rpm, ratio, specific, flywheel = DOC_ROWS[power]
    b = delphin(float(power), rpm)
    assert close(b["recharge_ratio"], ratio)
    assert close(b["specific_power"], specific)
    assert close(b["flywheel_energy"], flywheel)
    theory = (ROOT / "docs" / "theory.md").read_text()
    row = next(ln for ln in theory.splitlines() if ln.startswith(f"| {power} W |"))
    assert f"| {ratio} × | {specific} W/kg | {flywheel} J" in row, row
    if power in ("5.24", "1.30"):
        readme = " ".join((ROOT / "README.md").read_text().split())
        assert f"({power} W) recharges in {ratio} ×" in readme or (
            f"({power} W) in {ratio} ×" in readme), power
        assert f"({specific} W/kg)" in readme


def test_harvest_share_at_10_w():
    """81 W of work against 10 W harvested: 81 / 91 of the time harvesting, no run-down."""
    assert delphin(10.0)["harvest_share_needed"] == pytest.approx(81.0 / 91.0, rel=1e-14)


def test_json_is_strict_nan_and_inf_are_null(tmp_path):
    from gyrowave.budget import Mission

    m = load_mission(None, {"mission.hotel_load": 10.0})
    rows = [{"wave.omega": 1.0, **budget(m, math.nan, 30000.0, I_YY)},
            {"wave.omega": 2.0, **budget(m, 5.0, 30000.0, I_YY)}]
    r = Mission(budget(m, 5.0, 30000.0, I_YY), {"description": "test", "per": "wave.omega"},
                m, schedule=rows)
    r.to_json(tmp_path / "m.json")
    d = json.loads((tmp_path / "m.json").read_text(),
                   parse_constant=lambda c: pytest.fail(f"non-standard JSON {c}"))
    assert d["recharge_time"] is None and d["schedule"][0]["harvested_power"] is None
    assert "never" in r.table()


def test_from_a_file_that_is_not_a_result(tmp_path, capsys):
    import h5py

    from gyrowave.cli import main

    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = [1.0]
    text = tmp_path / "c.toml"
    text.write_text("[mission]\n")
    for path, words in ((tmp_path / "none.h5", "no such file"),
                        (other, "an HDF5 file of another kind; expected a run file, a sweep "
                                "cube, a tune record or a power matrix"),
                        (text, "not a readable HDF5 file")):
        assert main(["mission", "--from", str(path)]) == 2
        err = capsys.readouterr().err
        assert str(path) in err and words in err, err
