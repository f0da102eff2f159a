"""Configuration: defaults equal Table I, partial files, overrides, and clear refusals."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gyrowave.cli import main
from gyrowave.config import Config, ConfigError, all_keys, key_info, load_config
from gyrowave.sea import SEA_KEYS

REPO = Path(__file__).resolve().parents[1]


def test_paper_toml_is_the_defaults():
    assert load_config(REPO / "configs" / "paper.toml") == Config()


def test_paper_toml_holds_table_i_with_units():
    """Every Table I key is in configs/paper.toml, and each key with a unit carries it as
    "[unit]" in its comment."""
    lines, section = {}, None
    for raw in (REPO / "configs" / "paper.toml").read_text().splitlines():
        text = raw.strip()
        if text.startswith("["):
            section = text.strip("[]")
        elif "=" in text and not text.startswith("#"):
            lines[f"{section}.{text.split('=')[0].strip()}"] = text
    table_i = [k for k in all_keys() if k.split(".")[0] in ("auv", "flywheel", "pto", "wave")
               and not key_info(k)["replaces"]  # wave.height, wave.period: alternatives
               and k.removeprefix("wave.") not in SEA_KEYS]  # an irregular sea's: not Table I
    table_i += ["simulation.duration", "simulation.dt", "simulation.ramp"]
    missing = [k for k in table_i if k not in lines]
    assert not missing, missing
    for dotted, text in lines.items():
        if key_info(dotted)["unit"]:
            assert "#" in text and "[" in text.split("#", 1)[1], dotted


def test_partial_file_and_override(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[wave]\nomega = 3.0\n[pto]\ndamping = 2.5\n")
    cfg = load_config(p, ["pto.damping=1.5", "simulation.coupling=published"])
    assert cfg.wave.omega == 3.0
    assert cfg.pto.damping == 1.5  # the command line wins over the file
    assert cfg.simulation.coupling == "published"
    assert cfg.flywheel.spin_rpm == Config().flywheel.spin_rpm


def test_to_toml_round_trip():
    from gyrowave.config import config_from_toml

    cfg = load_config(None, ["wave.omega=2.2", "pto.restoring_law=linear"])
    assert config_from_toml(cfg.to_toml()) == cfg


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("wave.omga=3", "did you mean 'wave.omega'"),
        ("pto.damping=-1", "pto.damping = -1.0 is out of range; accepted: >= 0 N m s"),
        ("pto.damping=nan", "pto.damping = nan: not a finite number"),
        ("flywheel.spin_rpm=inf", "flywheel.spin_rpm = inf: not a finite number"),
        ("pto.damping=abc", "pto.damping = 'abc': expected a number"),
        ("auv.pitch_inertia=-2", "auv.pitch_inertia"),
        ("pto.restoring_law=cubic", "accepted: one of 'sine', 'linear', 'none'"),
        ("simulation.coupling=paper", "one of 'conservative', 'published'"),
        ("simulation.solver=euler", "simulation.solver"),
        ("simulation.max_steps=1.5", "expected an integer"),
        ("simulation.dt=0.07", "whole number of output steps"),
        ("simulation.average_from=300", "must be < simulation.duration"),
        ("hydro.submergence=0.1", "hull must be fully submerged"),
        ("nosection", "expected SECTION.KEY=VALUE"),
        ("foo.bar=1", "unknown configuration key 'foo.bar'"),
        ("simulation.max_hull_angle=0",
         "simulation.max_hull_angle = 0.0 is out of range; accepted: > 0 and <= 90 deg"),
        ("simulation.max_hull_angle=91",
         "simulation.max_hull_angle = 91.0 is out of range; accepted: > 0 and <= 90 deg"),
        ("auv.roll_damping_ratio=1",
         "auv.roll_damping_ratio = 1.0 is out of range; accepted: >= 0 and < 1"),
        ("auv.roll_damping_ratio=-0.01",
         "auv.roll_damping_ratio = -0.01 is out of range; accepted: >= 0 and < 1"),
    ],
)
def test_bad_values_are_refused_with_the_key(override, fragment):
    with pytest.raises(ConfigError) as err:
        load_config(None, [override])
    assert fragment in str(err.value)


def test_unknown_section_and_bad_toml(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[wavee]\nomega = 3\n")
    with pytest.raises(ConfigError, match=r"unknown section \[wavee\]; did you mean \[wave\]"):
        load_config(p)
    p.write_text("[wave\nomega = ")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(p)
    with pytest.raises(ConfigError, match="config file not found"):
        load_config(tmp_path / "missing.toml")


def test_cli_error_is_one_line_exit_2(capsys, tmp_path):
    rc = main(["simulate", "--set", "wave.omega=17.5", "--out", str(tmp_path / "r.h5")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("gyrowave: error: wave.omega = 17.5 rad/s")
    assert "accepted: 0.2 to 16 rad/s" in err
    assert not (tmp_path / "r.h5").exists()


def test_console_script_refuses_without_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "gyrowave.cli", "simulate", "--set",
                           "pto.damping=-3", "--out", str(tmp_path / "r.h5")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "pto.damping = -3.0 is out of range; accepted: >= 0 N m s" in proc.stderr


# --- the loader never shows a traceback: fuzzed values and types for every key -------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def _near_valid(key: str):
    """Values around what the key accepts: its default scaled, its choices, its bounds."""
    info = key_info(key)
    d = info["default"]
    out = [st.just(d)]
    if info.get("choices"):
        out.append(st.sampled_from(info["choices"]))
    if isinstance(d, (int, float)) and not isinstance(d, bool):
        out.append(st.floats(-3, 3).map(lambda e, d=d: type(d)(d * 10**e) if d else e))
        out += [st.just(v) for v in (info.get("lo"), info.get("hi")) if v is not None]
    if d is None:  # a stated key (wave.height, wave.period): not given by default
        out.append(st.floats(-3, 3).map(lambda e: 10**e))
    return st.one_of(out)


_SCALAR = st.one_of(st.booleans(), st.integers(-2**63, 2**63 - 1), st.floats(),
                    st.text(max_size=8), st.datetimes(), st.dates())
_ANY = st.recursive(_SCALAR, lambda inner: st.lists(inner, max_size=3)
                    | st.dictionaries(st.text(max_size=5), inner, max_size=3), max_leaves=5)
_KEYS = st.sampled_from([*all_keys(), "wave.omga", "auv", "nosection.x", "pto.damping.x"])


@st.composite
def _updates(draw):
    keys = draw(st.lists(_KEYS, max_size=6, unique=True))
    return {k: draw(st.one_of(_near_valid(k), _ANY) if k in all_keys() else _ANY)
            for k in keys}


def _load_or_config_error(*args, **kwargs):
    try:
        cfg = load_config(*args, **kwargs)
    except ConfigError as e:
        assert str(e) and "\n" not in str(e).strip()
        return None
    from gyrowave.config import config_from_toml

    assert config_from_toml(cfg.to_toml()) == cfg  # what was accepted validates again
    return cfg


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(updates=_updates(), huge=st.integers(2**64, 10**400))
def test_loader_fuzz_sees_only_config_errors(tmp_path_factory, updates, huge):
    """Random TOML values and types for every key of every section, as a parsed document,
    as a file, and as overrides (a dict, and a list of "k=v"), plus integers beyond float
    range: the loader accepts or raises ConfigError, nothing else."""
    import tomllib

    import tomli_w

    doc: dict = {}
    for dotted, value in updates.items():
        section, _, name = dotted.partition(".")
        if name:
            body = doc.setdefault(section, {})
            if isinstance(body, dict):
                body[name] = value
        else:
            doc[section] = value
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        text = None  # not expressible in TOML (a top-level scalar, ...): no file to write
    if text is not None:
        parsed = tomllib.loads(text)
        by_doc = _load_or_config_error(None, doc=parsed)
        p = tmp_path_factory.mktemp("fuzz") / "c.toml"
        p.write_text(text)
        assert _load_or_config_error(p) == by_doc
    _load_or_config_error(None, updates)
    items = []
    for dotted, value in updates.items():
        try:
            items.append(f"{dotted}={tomli_w.dumps({'v': value}).partition('=')[2].strip()}")
        except (TypeError, ValueError):
            items.append(f"{dotted}={value}")
    _load_or_config_error(None, items)
    _load_or_config_error(None, {"simulation.max_steps": huge})
    _load_or_config_error(None, {"wave.omega": huge})
    _load_or_config_error(None, [f"wave.omega={huge}"])


@pytest.mark.parametrize("overrides", [
    {"wave.omega": 4.76}, ["wave.omega=4.76"], ("wave.omega=4.76",)])
def test_overrides_are_a_dict_or_a_list_everywhere(overrides):
    assert load_config(None, overrides).wave.omega == 4.76
    import gyrowave

    assert gyrowave.load_config(None, overrides) == load_config(None, ["wave.omega=4.76"])
    assert Config().replace(**{"wave.omega": 4.76}) == load_config(None, overrides)


@pytest.mark.parametrize("bad, fragment", [
    ("wave.omega=4.76", "expected a dict"),
    (5, "expected a dict"),
    ([5], "expected a string SECTION.KEY=VALUE"),
    ({5: 1.0}, "is not a string"),
])
def test_overrides_of_another_kind_are_refused(bad, fragment):
    with pytest.raises(ConfigError, match=fragment):
        load_config(None, bad)


def test_informational_keys_are_marked_and_change_nothing(table):
    """auv.mass, auv.displacement and auv.bg: recorded, used by no computation (so a sweep's
    resume check ignores them), and documented as such. Table I's C55 = 9.4137 N m/rad is
    not rho g V BG with standard constants (docs/theory.md section 1), so it stays a key."""
    from gyrowave.edge import system_params
    from gyrowave.physics.model import resolve

    info = [k for k in all_keys() if key_info(k).get("informational")]
    assert sorted(info) == ["auv.bg", "auv.displacement", "auv.mass"]
    for k in info:
        assert "informational" in key_info(k)["doc"]
    base = load_config()
    other = base.replace(**{"auv.mass": 1.0, "auv.displacement": 1.0, "auv.bg": 1.0})
    a, b = resolve(system_params(base), table), resolve(system_params(other), table)
    assert all(np.array_equal(x, y) for x, y in zip(jax_leaves(a), jax_leaves(b)))
    rho_g_v_bg = 1025.0 * 9.81 * base.auv.displacement * base.auv.bg
    assert abs(rho_g_v_bg / base.auv.pitch_restoring - 1) > 5e-3  # 9.4705 vs 9.4137
    assert "informational" in (REPO / "README.md").read_text()


def jax_leaves(tree):
    import jax

    return jax.tree_util.tree_leaves(tree)


def test_assemble_is_the_one_way_in(tmp_path):
    """A Config, a path or None, plus overrides in either form, into one validated object:
    the config's overrides applied over the file, each asked-for section's table with its
    own overrides set in it (sweep.axes.KEY nested), the rest refused as unknown keys."""
    from gyrowave.config import Config, ConfigError, assemble

    p = tmp_path / "c.toml"
    p.write_text('[wave]\nomega = 3.0\n[sweep]\nchunk_size = 4\n[sweep.axes]\n'
                 '"pto.damping" = [0.3, 3.0]\n[mission]\nhotel_load = 5.0\n')
    got = assemble(p, ["wave.period=2.0", "sweep.axes.wave.omega=[1.0, 2.0]",
                       "sweep.memory_mb=64"], ("sweep",))
    assert got.config.wave.period == 2.0  # the override's stated key replaces the file's pair
    assert got.config_overrides == {"wave.period": 2.0}
    assert got.section("sweep") == {"chunk_size": 4, "memory_mb": 64,
                                    "axes": {"pto.damping": [0.3, 3.0],
                                             "wave.omega": [1.0, 2.0]}}
    assert got.tables["sweep"]["axes"] == {"pto.damping": [0.3, 3.0]}  # the file untouched
    same = assemble(p, {"wave.period": 2.0, "sweep.memory_mb": 64}, ("sweep",))
    assert same.config == got.config
    given = assemble(Config(), {"pto.damping": 2.0}, ("mission",))
    assert given.config.pto.damping == 2.0 and given.tables == {"mission": None}
    none = assemble(p, {"mission.hotel_load": 1.0}, ("mission",), build=False)
    assert none.config is None and none.tables["mission"] == {"hotel_load": 5.0}
    assert none.section_overrides == {"mission": {"mission.hotel_load": 1.0}}
    with pytest.raises(ConfigError, match="unknown configuration key 'sweep.memory_mb'"):
        assemble(None, ["sweep.memory_mb=64"])  # no sweep asked for: not a config key
    with pytest.raises(ConfigError, match="expected a Config, a path"):
        assemble(5)
    with pytest.raises(ConfigError, match="expected a dict"):
        assemble(None, "wave.omega=3.0")
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\naxes = 5\n')
    with pytest.raises(ConfigError, match="sweep.axes = 5 in the file is not a table of axes"):
        assemble(bad, ["sweep.axes.wave.omega=[1.0]"], ("sweep",)).section("sweep")
