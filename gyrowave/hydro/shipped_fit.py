"""The shipped table's radiation fit, done offline and stored beside the table.

``gyrowave/data/hydro_default.radiation.json`` holds :func:`gyrowave.hydro.radiation.
fit_record` of the fit of the shipped table (order, R^2, poles, passivity, the realisation)
and the SHA-256 of what it was fitted to (:func:`table_key`). :func:`gyrowave.hydro.table.
radiation_fit` reads it for the shipped table instead of fitting at run time, and fits any
other table (a user's, or the shipped one changed) itself. Made by
``python tools/make_radiation_fit.py``; ``tests/test_radiation.py`` checks that it is the fit
of the table as shipped, to round-off.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

SHIPPED = Path(__file__).resolve().parents[1] / "data" / "hydro_default.radiation.json"


def table_key(omega, added_mass, damping, a_inf: float) -> str:
    """The SHA-256 of a fit's inputs: A_inf [kg m^2], then the frequencies [rad/s], A55
    [kg m^2] and B55 [N m s] as float64."""
    h = hashlib.sha256(np.float64(a_inf).tobytes())
    for c in (omega, added_mass, damping):
        h.update(np.ascontiguousarray(c, dtype=np.float64).tobytes())
    return h.hexdigest()


def from_record(rec: dict, omega):
    """The :class:`gyrowave.hydro.radiation.RadiationFit` a :func:`fit_record` describes,
    for the table frequencies ``omega`` [rad/s] it was fitted at."""
    from .radiation import RadiationFit

    real = rec["realisation"]
    n = int(rec["order"])
    return RadiationFit(
        order=n, numerator=np.asarray(real["numerator"], float),
        denominator=np.asarray(real["denominator"], float), a_inf=float(rec["a_inf_kg_m2"]),
        A=np.asarray(real["A"], float).reshape(n, n), B=np.asarray(real["B"], float).reshape(n, 1),
        C=np.asarray(real["C"], float).reshape(1, n),
        poles=np.array([complex(re, im) for re, im in rec["poles_rad_s"]]),
        r2_added_mass=float(rec["r2_added_mass"]), r2_damping=float(rec["r2_damping"]),
        min_real_part=float(rec["min_re_K_N_m_s"]),
        min_real_part_omega=float(rec["min_re_K_at_rad_s"]),
        omega=np.asarray(omega, float), history=tuple(tuple(h) for h in rec["history"]),
        blocks=tuple(int(b) for b in real["blocks"]))


def shipped_fit(key: str, omega):
    """The stored fit where ``key`` (:func:`table_key`) is the one it was fitted to, else
    None."""
    if not SHIPPED.exists():
        return None
    rec = json.loads(SHIPPED.read_text())
    return from_record(rec, omega) if rec.get("table_sha256") == key else None
