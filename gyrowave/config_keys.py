"""The configuration's keys: one frozen dataclass per TOML section (Table I's defaults).

Each field's metadata carries its unit, its meaning and its accepted range (and whether it
is informational, read by no computation, or an alternative way to state another key):
the single source for validation (:mod:`gyrowave.config`) and for the generated reference
(``docs/config-reference.md``, ``tools/make_docs.py``). Import them from
:mod:`gyrowave.config`, which re-exports every one.
"""

from __future__ import annotations

from dataclasses import dataclass, field


def key(default, unit="", doc="", *, lo=None, hi=None, lo_open=False, hi_open=False,
         choices=None, informational=False, replaces=None):
    # informational: recorded with the results, read by no computation (so a change of it
    # cannot change a result, and a sweep's resume check ignores it)
    # replaces: the key this one is an alternative way to state (see STATED)
    meta = dict(unit=unit, doc=doc, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                choices=choices, informational=informational, replaces=replaces)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class AUVConfig:
    """The hull and its rigid-body pitch properties (Table I).

    ``mass``, ``displacement`` and ``bg`` are informational: Table I's values, recorded
    with every result, used by no computation. The pitch restoring C55 is its own key and
    does not follow them: rho g V BG reproduces Table I's 9.4137 N m/rad with no standard
    constants (1025 kg/m^3 and 9.81 m/s^2 give 9.4705; m g BG gives 9.4725).
    """

    length: float = key(2.0, "m", "overall hull length (capsule)", lo=0.0, lo_open=True)
    diameter: float = key(0.243, "m", "hull diameter", lo=0.0, lo_open=True)
    mass: float = key(83.965, "kg", "vehicle mass (informational: used by no computation)",
                       lo=0.0, lo_open=True, informational=True)
    displacement: float = key(0.0819, "m^3", "displaced volume (informational: used by no "
                               "computation)", lo=0.0, lo_open=True, informational=True)
    pitch_inertia: float = key(15.8106, "kg m^2", "pitch mass moment of inertia I55",
                                lo=0.0, lo_open=True)
    pitch_restoring: float = key(9.4137, "N m/rad", "pitch restoring coefficient C55 "
                                  "(Table I; set directly, not derived from auv.mass, "
                                  "auv.displacement or auv.bg)", lo=0.0)
    vcg_from_top: float = key(0.133, "m", "centre of gravity below the hull top", lo=0.0)
    bg: float = key(0.0115, "m", "metacentric lever BG (informational: used by no "
                     "computation)", lo=0.0, informational=True)
    lcg_from_bow: float = key(1.0, "m", "centre of gravity aft of the bow", lo=0.0)
    roll: bool = key(False, "", "free roll (pitch-and-roll model) instead of 1-DOF pitch")
    roll_inertia: float = key(0.62, "kg m^2", "roll mass moment of inertia I44 about the CoG "
                               "(an estimate: Table I gives none; 1/2 m r^2 = 0.62)",
                               lo=0.0, lo_open=True)
    roll_restoring: float = key(9.4137, "N m/rad", "roll restoring C44 = rho g V BG "
                                 "(= C55 for a submerged hull)", lo=0.0)
    roll_damping_ratio: float = key(0.0, "", "viscous roll damping as a fraction of "
                                     "critical, zeta: B44 + 2 zeta sqrt(C44 (I44 + A44)) "
                                     "(an estimate: potential flow alone gives <= 0.003, "
                                     "real hulls with fins 0.02 to 0.10; 0: radiation only)",
                                     lo=0.0, hi=1.0, hi_open=True)


@dataclass(frozen=True)
class FlywheelConfig:
    """The spinning flywheel, held at constant spin by its motor."""

    spin_rpm: float = key(30000.0, "rpm", "flywheel spin rate (constant)", lo=0.0, hi=1.0e6)
    spin_inertia: float = key(0.004, "kg m^2", "spin-axis inertia I_yy", lo=0.0)
    transverse_inertia: float = key(0.0034, "kg m^2", "transverse inertia I_xx = I_zz",
                                     lo=0.0)
    # Spin motor losses (docs/theory.md, "Losses and net power"); all off by default. No
    # measured values for ISWEC's or this harvester's flywheel were found: none is offered.
    bearing_torque: float = key(0.0, "N m", "spin motor losses: constant bearing friction "
                                 "torque tau_c of the flywheel (0: none; no typical value "
                                 "found for ISWEC)", lo=0.0)
    bearing_viscous: float = key(0.0, "N m s", "spin motor losses: viscous bearing "
                                  "coefficient c_v, torque c_v omega (0: none)", lo=0.0)
    windage: float = key(0.0, "N m s^2", "spin motor losses: windage coefficient k_w, "
                          "torque k_w omega^2 (0: none)", lo=0.0)
    motor_efficiency: float = key(1.0, "", "spin motor efficiency eta_m: holding power "
                                   "(tau_c + c_v omega + k_w omega^2) omega / eta_m, plus "
                                   "(1 - eta_m) mean |drive power| on the reactive exchange "
                                   "(1: ideal)", lo=0.0, hi=1.0, lo_open=True)


@dataclass(frozen=True)
class PTOConfig:
    """The power take-off on the precession (gimbal) axis."""

    damping: float = key(0.3, "N m s", "PTO damping B_g; power P = B_g beta_dot^2", lo=0.0)
    inertia: float = key(0.0034, "kg m^2", "PTO inertia I_g about the precession axis",
                          lo=0.0)
    restoring_law: str = key("sine", "", "restoring torque law C_g(beta)",
                              choices=("sine", "linear", "none"))
    restoring_coefficient: float = key(5.0, "N m", "restoring coefficient c: "
                                        "sine c sin(beta - pi/2), linear c (beta - pi/2)",
                                        lo=0.0)
    # Losses (docs/theory.md, "Losses and net power"); all off by default.
    friction_viscous: float = key(0.0, "N m s", "gimbal friction: viscous coefficient b_f "
                                   "on the precession axis, torque b_f beta_dot (0: none)",
                                   lo=0.0)
    friction_coulomb: float = key(0.0, "N m", "gimbal friction: Coulomb torque tau_f, "
                                   "smoothed as tau_f tanh(beta_dot / pto.friction_width) "
                                   "(0: none)", lo=0.0)
    friction_width: float = key(0.01, "rad/s", "width w of the Coulomb friction's tanh "
                                 "smoothing (small against the precession rates, ~1 rad/s)",
                                 lo=0.0, lo_open=True)
    efficiency: float = key(1.0, "", "plain generator efficiency eta: electrical = eta x "
                             "mechanical PTO power (1: ideal); not with "
                             "pto.winding_resistance > 0", lo=0.0, hi=1.0, lo_open=True)
    gear_ratio: float = key(1.0, "", "generator two-port: gear ratio N (generator shaft "
                             "turns per gimbal turn)", lo=0.0, lo_open=True)
    torque_constant: float = key(1.0, "N m/A", "generator two-port: torque constant k_t; "
                                  "current I = tau_pto / (N k_t)", lo=0.0, lo_open=True)
    winding_resistance: float = key(0.0, "ohm", "generator two-port: winding resistance R; "
                                     "copper loss I^2 R (0: none)", lo=0.0)


@dataclass(frozen=True)
class WaveConfig:
    """A regular head wave, given by amplitude and omega or by height and period.

    ``height`` H [m] replaces ``amplitude`` (a = H / 2) and ``period`` T [s] replaces
    ``omega`` (omega = 2 pi / T); each pair is stated by one key. The model reads the
    resolved ``amplitude`` and ``omega``; a stated ``height`` or ``period`` is kept beside
    them (None when not stated), so a result file says how the wave was given.
    """

    omega: float = key(4.76, "rad/s", "wave frequency (inside the hydrodynamic table); "
                        "derived from wave.period when that is given", lo=0.0, lo_open=True)
    amplitude: float = key(0.1, "m", "wave amplitude; < hydro.submergence - "
                            "auv.diameter/2 (the trough must not uncover the hull); derived "
                            "from wave.height when that is given", lo=0.0)
    height: float | None = key(None, "m", "wave height H, crest to trough, in place of "
                                "wave.amplitude (a = H / 2; so H < 2 (hydro.submergence - "
                                "auv.diameter/2))", lo=0.0, replaces="wave.amplitude")
    period: float | None = key(None, "s", "wave period T, in place of wave.omega (omega = "
                                "2 pi / T; inside the hydrodynamic table: 0.393 to 31.4 s "
                                "for the shipped one)", lo=0.0, lo_open=True,
                                replaces="wave.omega")
    # ---- an irregular sea (issue 18; docs/theory.md section 11): read only when
    # wave.spectrum is not "regular", and then the regular keys above are not read ----
    spectrum: str = key("regular", "", "'regular' (one wave: wave.omega, wave.amplitude) or "
                         "an irregular sea: 'jonswap', 'bretschneider' (Pierson-Moskowitz "
                         "with Hs and Tp) or 'file' (a CSV of S(omega) or of a measured elevation "
                         "eta(t): wave.spectrum_file); "
                         "an irregular sea reads none of wave.omega, wave.amplitude, "
                         "wave.height, wave.period (giving one is refused) and needs "
                         "simulation.radiation = 'state-space'",
                         choices=("regular", "jonswap", "bretschneider", "file"))
    significant_height: float | None = key(None, "m", "significant wave height Hs of the "
                                            "spectrum (jonswap, bretschneider)", lo=0.0,
                                            lo_open=True)
    peak_period: float | None = key(None, "s", "spectral peak period Tp (jonswap, "
                                     "bretschneider); or state wave.energy_period",
                                     lo=0.0, lo_open=True)
    energy_period: float | None = key(None, "s", "energy period Te, in place of "
                                       "wave.peak_period: Tp = Te / F(gamma), F = 0.8255 + "
                                       "0.03852 g - 0.005537 g^2 + 0.0003154 g^3 (ITTC 2002; "
                                       "g = wave.gamma, 1 for bretschneider: F = 0.8588)",
                                       lo=0.0, lo_open=True, replaces="wave.peak_period")
    gamma: float | None = key(None, "", "JONSWAP peak enhancement (required for jonswap: no "
                               "default rule; bretschneider takes none)", lo=1.0, hi=7.0)
    seed: int = key(0, "", "random phases of the sea's components: phi_k from the "
                     "counter-based key (wave.seed, k) (the same at any chunk size, executor "
                     "or cell position: common random phases across the other axes)",
                     lo=0, hi=2**32 - 1)
    components: int = key(120, "", "number of spectral components (a target: the record's "
                           "repeat period T_r = 2 pi components / (omega_max - omega_min) is "
                           "rounded to a whole even number of simulation.dt, so the count "
                           "may differ by one; 120 fits the default 200 s run: T_r = 96.7 s)",
                           lo=1, hi=100_000)
    omega_min: float = key(0.2, "rad/s", "lowest component frequency (inside the "
                            "hydrodynamic table)", lo=0.0, lo_open=True)
    omega_max: float = key(8.0, "rad/s", "highest component frequency (inside the "
                            "hydrodynamic table: 0.2 to 16 rad/s for the shipped one)",
                            lo=0.0, lo_open=True)
    spectrum_file: str | None = key(None, "", "CSV for wave.spectrum = 'file', its header "
                                     "saying what it holds: S(omega), 'omega [rad/s],S "
                                     "[m^2 s/rad]' or 'f [Hz],S [m^2/Hz]' (linear between "
                                     "rows; no extrapolation; phases from wave.seed), or a "
                                     "measured elevation, 't [s],eta [m]' (uniformly "
                                     "sampled; repeated with period N dt, a whole even "
                                     "number of simulation.dt; its FFT's components in "
                                     "wave.omega_min..wave.omega_max, below pi / dt, and "
                                     "their phases; no wave.components, no wave.seed): "
                                     "docs/file-formats.md")


@dataclass(frozen=True)
class HydroConfig:
    """Where the hydrodynamic coefficients come from."""

    source: str = key("default", "", "'default' (the shipped table) or a path to a "
                       "Capytaine NetCDF (.nc) or a CSV table (.csv)")
    submergence: float = key(0.3, "m", "depth of the hull axis below the free surface",
                              lo=0.0, lo_open=True)
    panel_size: float = key(0.04, "m", "target panel size for `gyrowave hydro compute`",
                             lo=0.0, lo_open=True)


@dataclass(frozen=True)
class SimulationConfig:
    """Time integration and statistics."""

    duration: float = key(200.0, "s", "simulated time", lo=0.0, lo_open=True)
    dt: float = key(0.05, "s", "output step (not the integration step)", lo=0.0,
                     lo_open=True)
    ramp: float = key(40.0, "s", "length of the linear excitation ramp", lo=0.0)
    average_from: float = key(100.0, "s", "earliest start of the statistics window: each "
                               "cell averages over the largest even number of whole wave "
                               "periods that ends at simulation.duration and starts at or "
                               "after this (docs/theory.md section 4)", lo=0.0)
    coupling: str = key("conservative", "", "gyroscopic coupling reading",
                         choices=("conservative", "published", "literal"))
    solver: str = key("exprk4", "", "integrator: 'exprk4' (fixed-step exponential, "
                       "stiff-aware), 'exprk4g' (the same fixed step with the gyroscopic "
                       "(phi_dot, beta, beta_dot) block as its linear part: docs/theory.md "
                       "section 7) or a diffrax adaptive solver",
                       choices=("exprk4", "exprk4g", "tsit5", "dopri8", "kvaerno5"))
    rtol: float = key(1e-8, "", "relative tolerance of the adaptive step control",
                       lo=0.0, lo_open=True, hi=1.0)
    atol: float = key(1e-9, "", "absolute tolerance of the adaptive step control",
                       lo=0.0, lo_open=True)
    max_steps: int = key(2_000_000, "", "maximum number of integration steps", lo=1)
    substeps: int = key(0, "", "exprk4 integration steps per output step; 0: automatic, "
                         "h <= 1/60 s (conservative) or 1/240 s (published): 3 or 12 at "
                         "dt 0.05, more where the fastest cell of the run, sweep or tuned "
                         "box needs them (at most 64, said in one line)", lo=0)
    max_hull_angle: float = key(10.0, "deg", "largest pitch (and, with auv.roll, roll) "
                                 "amplitude of a result inside the model: the small-angle "
                                 "premise of linear seakeeping; a cell beyond it, or whose "
                                 "precession leaves the gimbal's range (0, pi), gets the "
                                 "status 'outside the model' (default 10: sin and cos "
                                 "within 0.5 % and 1.5 % of their linearisation; "
                                 "docs/theory.md section 3.6)", lo=0.0, lo_open=True, hi=90.0)
    start: str = key("rest", "", "initial state: 'rest' (at rest, the forcing ramped over "
                      "simulation.ramp) or 'steady' (the linear steady state of pitch and "
                      "precession at the cell's omega, the forcing at full amplitude from "
                      "t = 0: simulation.ramp is not applied)", choices=("rest", "steady"))
    radiation: str = key("constant", "", "pitch radiation model: 'constant' (the added "
                          "mass A55 [kg m^2] and damping B55 [N m s] of the table at the "
                          "wave frequency: regular waves only) or 'state-space' (the Cummins "
                          "equation: I55 + A_inf [kg m^2] and the fluid's memory, a "
                          "state-space fit of the table's A55 and B55 with R^2 >= 0.999, its "
                          "states appended to the state; roll keeps constant coefficients; "
                          "docs/theory.md section 12)", choices=("constant", "state-space"))
    lyapunov: bool = key(False, "", "the chaos indicator: carry a tangent vector through "
                          "the exprk4 solve (forward-mode, renormalised every output step) "
                          "and add the metrics lyapunov [1/s] (the finite-time Lyapunov "
                          "exponent over the statistics window), regime (0 linear, 1 "
                          "nonlinear periodic, 2 chaotic) and the precession's spectral "
                          "shares precession_nonlinear_share and precession_aperiodic_share "
                          "to a run, a cube and the summary; exprk4 and regular waves only; "
                          "costs 1.6x the solve's time: the paper grid 17 s -> 28 s on 2 cores "
                          "(docs/theory.md section 15, benchmarks/README.md)")


@dataclass(frozen=True)
class MissionConfig:
    """The vehicle's energy budget (``gyrowave mission``); defaults: the paper's Delphin2
    example (section V: 30 Ah, 21.6 V, 10 kg battery, 8 h of use, a 3 kg harvester).

    Read by :mod:`gyrowave.budget` only (not a section of :class:`Config`: no simulation
    reads it). The battery is stated as ``battery_capacity`` [Wh] or as ``battery_ah`` [Ah]
    with ``battery_voltage`` [V], one way per layer (a file, a set of overrides).
    """

    hotel_load: float = key(0.0, "W", "the vehicle's draw while it harvests (surfaced, "
                             "sensors and computer on); 0: the paper's Delphin2 example, "
                             "all harvested power recharges the battery (comparable AUVs "
                             "draw 10-30 W, paper ref. [27])", lo=0.0)
    battery_capacity: float | None = key(None, "Wh", "battery energy, in place of "
                                          "mission.battery_ah x mission.battery_voltage",
                                          lo=0.0, lo_open=True)
    battery_ah: float | None = key(30.0, "Ah", "battery charge (Delphin2: 30 Ah); with "
                                    "mission.battery_voltage", lo=0.0, lo_open=True)
    battery_voltage: float | None = key(21.6, "V", "battery nominal voltage (Delphin2: "
                                         "21.6 V); with mission.battery_ah", lo=0.0,
                                         lo_open=True)
    battery_mass: float = key(10.0, "kg", "battery mass (Delphin2: 10 kg)", lo=0.0,
                               lo_open=True)
    usable_fraction: float = key(1.0, "", "share of the battery energy that is used "
                                  "(1: the paper's complete discharge and recharge)",
                                  lo=0.0, lo_open=True, hi=1.0)
    operation_time: float = key(8.0, "h", "time the usable energy lasts in submerged "
                                 "work (Delphin2: about 8 h); sets the operating power",
                                 lo=0.0, lo_open=True)
    harvester_mass: float = key(3.0, "kg", "mass of the whole gyroscopic harvester "
                                 "(the paper assumes about 3 kg)", lo=0.0, lo_open=True)
    harvested_power: float | None = key(None, "W", "a given harvested power, in place of "
                                         "a simulated one (or --from FILE.h5)", lo=0.0)
    duty_cycle: float = key(0.5, "", "share of the time spent harvesting in a cycle of "
                             "harvesting and submerged work (an illustration: the paper "
                             "gives none)", lo=0.0, hi=1.0, hi_open=True)
