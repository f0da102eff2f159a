"""Wave spectra S(omega) and their integral parameters, in jax.numpy (vmappable, differentiable).

Units: omega [rad/s], S(omega) [m^2 s/rad], significant height Hs [m], periods [s]. The
formulas are those of IEC TS 62600-2 Ed. 2 (2019) Annex C.2 as MHKiT 1.1.2 implements them
(``mhkit.wave.resource.pierson_moskowitz_spectrum`` and ``jonswap_spectrum``), which state
them in f [Hz]; written here in omega with S(omega) = S(f) / (2 pi), f = omega / (2 pi)::

    Bretschneider (Pierson-Moskowitz with Hs and Tp), omega_p = 2 pi / Tp:
        S_PM(omega) = (5/16) Hs^2 omega_p^4 omega^-5 exp(-(5/4) (omega_p / omega)^4)

    JONSWAP:
        S_J(omega) = C(gamma) S_PM(omega) gamma^r,
        r = exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2)),
        sigma = 0.07 for omega <= omega_p, 0.09 above       (sigma_a, sigma_b)
        C(gamma) = 1 - 0.287 ln(gamma)                      (normalisation = "iec")

The "iec" normalisation is the standard's and MHKiT's (Goda's approximation); with it the
continuous JONSWAP spectrum's Hm0 = 4 sqrt(m0) is not exactly Hs: it is 0.12 % high at
gamma = 3.3, 0.88 % low at gamma = 7 and exact at gamma = 1 (:func:`iec_normalisation_error`;
docs/theory.md section 11). ``normalisation = "exact"`` replaces C by the value that makes
m0 = Hs^2 / 16 exactly, computed by quadrature (:func:`jonswap_exact_normalisation`); it is
not the standard's, so it is an option, and the default is "iec" (what MHKiT computes).
MHKiT, when gamma is not given, picks it from Tp / sqrt(Hs) (a DNV rule); gyrowave has no
hidden default: gamma is always stated.

Moments (on any grid, as the rectangle rule that the discretised sea carries):
m_n = sum_k omega_k^n S(omega_k) d_omega [m^2 (rad/s)^n]; Hm0 = 4 sqrt(m0) [m];
Te = 2 pi m_-1 / m0 [s] (in f: Te = m_-1(f) / m0, IEC TS 62600-101 eq. 13; m_-1(f) =
2 pi m_-1(omega)); the deep-water energy flux J = rho g^2 m_-1(f) / (4 pi) = rho g^2
m_-1(omega) / 2 [W/m] (IEC TS 62600-100 Ed. 2 eq. 8, = rho g^2 Hm0^2 Te / (64 pi)).

Edge checks (Python floats, raise :class:`~gyrowave.config.ConfigError` naming the key):
:func:`check_sea_state`. Inside jitted code nothing raises.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from ..config import ConfigError

#: Peak-width parameters of JONSWAP (IEC TS 62600-2 Annex C.2): below / above the peak.
SIGMA_A = 0.07
SIGMA_B = 0.09
#: Water density [kg/m^3] and gravity [m/s^2] of the energy flux by default (MHKiT's defaults:
#: sea water 1025 kg/m^3, standard gravity 9.80665 m/s^2).
RHO_SEA = 1025.0
G_STANDARD = 9.80665
#: gamma range of the JONSWAP formulas and of the Te -> Tp fit (IEC TS 62600-2: 1 to 7).
GAMMA_RANGE = (1.0, 7.0)
SPECTRA = ("bretschneider", "jonswap")
NORMALISATIONS = ("iec", "exact")


def _safe_omega(omega):
    """omega with 0 (and negatives) replaced by 1, and the mask of omega > 0: S is 0 there
    with a finite gradient (jnp.where on an unsafe branch would give NaN gradients)."""
    omega = jnp.asarray(omega, dtype=float)
    pos = omega > 0
    return jnp.where(pos, omega, 1.0), pos


def bretschneider(omega, significant_height, peak_period):
    """Bretschneider (two-parameter Pierson-Moskowitz) spectrum S(omega) [m^2 s/rad].

    ``omega`` [rad/s] (any shape; S = 0 at omega <= 0), ``significant_height`` Hs [m],
    ``peak_period`` Tp [s]. IEC TS 62600-2 Annex C.2 (MHKiT ``pierson_moskowitz_spectrum``
    divided by 2 pi). Its m0 is exactly Hs^2 / 16 and its Te = (4/5)^(1/4) Gamma(5/4) Tp
    = 0.857 Tp (closed forms).
    """
    w, pos = _safe_omega(omega)
    wp = 2 * jnp.pi / peak_period
    s = (5.0 / 16.0) * significant_height**2 * wp**4 * w**-5 * jnp.exp(-1.25 * (wp / w) ** 4)
    return jnp.where(pos, s, 0.0)


def peak_enhancement(omega, peak_period, gamma):
    """The JONSWAP factor gamma^r (dimensionless) at ``omega`` [rad/s]; sigma 0.07 at and
    below the peak omega_p = 2 pi / Tp, 0.09 above (as MHKiT: f <= fp takes sigma_a)."""
    w = jnp.asarray(omega, dtype=float)
    wp = 2 * jnp.pi / peak_period
    sigma = jnp.where(w <= wp, SIGMA_A, SIGMA_B)
    r = jnp.exp(-((w - wp) ** 2) / (2 * sigma**2 * wp**2))
    return gamma**r


def iec_normalisation(gamma):
    """C(gamma) = 1 - 0.287 ln gamma (IEC TS 62600-2 Annex C.2; MHKiT), dimensionless."""
    return 1.0 - 0.287 * jnp.log(gamma)


# Quadrature of int 5 x^-5 exp(-5/4 x^-4) (gamma^r(x) - 1) dx, x = omega / omega_p: gamma^r - 1
# is below 1e-16 * (gamma - 1) outside x in [1 - 0.6, 1 + 0.8] (r < e^-36 there), so that
# finite interval is the whole integral to round-off. Composite Simpson on two panels that meet
# at x = 1 (sigma switches there, the integrand's slope jumps), 2001 nodes each (steps 3e-4
# and 4e-4, 1/230 of sigma), integrates each smooth piece to ~1e-13 (checked against 4x the
# nodes in tests/test_waves.py).
_PANELS = ((0.4, 1.0, SIGMA_A), (1.0, 1.8, SIGMA_B))
_PANEL_NODES = 2001


def _simpson_weights(n, h):
    w = np.ones(n)
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    return w * h / 3.0


def jonswap_shape_integral(gamma, nodes=_PANEL_NODES):
    """I(gamma) = int_0^inf S_PM(omega) gamma^r d omega / (Hs^2 / 16), dimensionless (> 1 for
    gamma > 1; independent of Hs and Tp). Differentiable in gamma; ``nodes`` (odd) per panel."""
    total = 1.0
    for a, b, sigma in _PANELS:
        x = np.linspace(a, b, nodes)
        wts = _simpson_weights(nodes, x[1] - x[0])
        base = 5.0 * x**-5 * np.exp(-1.25 * x**-4)
        r = np.exp(-((x - 1.0) ** 2) / (2 * sigma**2))
        total = total + jnp.sum(wts * base * (gamma**r - 1.0))
    return total


def jonswap_exact_normalisation(gamma):
    """The C that makes the continuous JONSWAP m0 = Hs^2 / 16 exactly: 1 / I(gamma)."""
    return 1.0 / jonswap_shape_integral(gamma)


def iec_normalisation_error(gamma):
    """Relative error of the continuous IEC-normalised JONSWAP Hm0 against Hs:
    sqrt(C_iec(gamma) I(gamma)) - 1 (dimensionless; 0 at gamma = 1)."""
    return jnp.sqrt(iec_normalisation(gamma) * jonswap_shape_integral(gamma)) - 1.0


def jonswap(omega, significant_height, peak_period, gamma, normalisation="iec"):
    """JONSWAP spectrum S(omega) [m^2 s/rad] (module docstring for the formula).

    ``omega`` [rad/s], ``significant_height`` Hs [m], ``peak_period`` Tp [s], ``gamma``
    (peak enhancement, 1 to 7, stated), ``normalisation`` "iec" (default: IEC TS 62600-2
    and MHKiT, C = 1 - 0.287 ln gamma) or "exact" (C = 1 / I(gamma), m0 = Hs^2 / 16).
    gamma = 1 is the Bretschneider spectrum.
    """
    if normalisation == "iec":
        c = iec_normalisation(gamma)
    elif normalisation == "exact":
        c = jonswap_exact_normalisation(gamma)
    else:
        raise ConfigError(f"normalisation = {normalisation!r}; accepted: "
                          f"{', '.join(NORMALISATIONS)}")
    return (c * bretschneider(omega, significant_height, peak_period)
            * peak_enhancement(omega, peak_period, gamma))


def spectrum(name, omega, significant_height, peak_period, gamma=None, normalisation="iec"):
    """S(omega) [m^2 s/rad] of ``name`` in :data:`SPECTRA` ("bretschneider" takes no gamma;
    "jonswap" needs it)."""
    if name == "bretschneider":
        if gamma is not None:
            raise ConfigError("wave.gamma is a JONSWAP parameter; wave.spectrum = "
                              "'bretschneider' takes none (it is JONSWAP with gamma = 1)")
        return bretschneider(omega, significant_height, peak_period)
    if name == "jonswap":
        if gamma is None:
            raise ConfigError("wave.spectrum = 'jonswap' needs wave.gamma (1 to 7; no "
                              "default rule)")
        return jonswap(omega, significant_height, peak_period, gamma, normalisation)
    raise ConfigError(f"wave.spectrum = {name!r}; accepted here: {', '.join(SPECTRA)}")


def peak_period_from_energy_period(energy_period, gamma):
    """Tp [s] of a JONSWAP sea of energy period Te [s]: Tp = Te / F(gamma),

        F(gamma) = 0.8255 + 0.03852 gamma - 0.005537 gamma^2 + 0.0003154 gamma^3,

    the fit of ITTC (2002), "The Specialist Committee on Waves, Final Report and
    Recommendations to the 23rd ITTC", Proc. 23rd ITTC vol. 2, Table A4, as MHKiT's
    ``energy_period_to_peak_period``. Use gamma = 1 for Bretschneider (F = 0.8588; the exact
    ratio is (4/5)^(1/4) Gamma(5/4) = 0.85718, so the fit is 0.19 % off there; over gamma 1
    to 7 its error against the exact Te / Tp is measured in docs/theory.md section 11).
    """
    factor = 0.8255 + 0.03852 * gamma - 0.005537 * gamma**2 + 0.0003154 * gamma**3
    return energy_period / factor


#: Te / Tp of the Bretschneider spectrum, exactly: (4/5)^(1/4) Gamma(5/4).
BRETSCHNEIDER_TE_OVER_TP = (4 / 5) ** 0.25 * math.gamma(1.25)


def moment(omega, s, d_omega, n):
    """m_n = sum omega^n S d_omega [m^2 (rad/s)^n] over a grid (rectangle rule; ``d_omega``
    [rad/s] a scalar or per-point bin widths). Points with omega <= 0 are left out."""
    w, pos = _safe_omega(omega)
    return jnp.sum(jnp.where(pos, w**n * s * d_omega, 0.0), axis=-1)


def significant_height(m0):
    """Hm0 = 4 sqrt(m0) [m] of the zeroth moment m0 [m^2]."""
    return 4.0 * jnp.sqrt(m0)


def energy_period(m_minus1, m0):
    """Te = 2 pi m_-1 / m0 [s] of omega-moments (m_-1 [m^2 s/rad], m0 [m^2]); the IEC's
    m_-1(f) / m0 with m_-1(f) = 2 pi m_-1(omega)."""
    return 2 * jnp.pi * m_minus1 / m0


def energy_flux(m_minus1, rho=RHO_SEA, g=G_STANDARD):
    """Deep-water omnidirectional energy flux J = rho g^2 m_-1(omega) / 2 [W/m] (IEC TS
    62600-100 eq. 8: rho g^2 m_-1(f) / (4 pi)); ``rho`` [kg/m^3] (default 1025), ``g``
    [m/s^2] (default 9.80665, as MHKiT)."""
    return rho * g**2 * m_minus1 / 2.0


def check_sea_state(significant_height=None, peak_period=None, energy_period=None,
                    gamma=None, spectrum_name="jonswap"):
    """Edge check of a sea state's keys (Python floats): raise ConfigError naming the key.

    Hs > 0 m; exactly one of Tp, Te > 0 s; for JONSWAP gamma in [1, 7] (stated); for
    Bretschneider no gamma. Returns the peak period Tp [s] (converted from Te if given).
    """
    if spectrum_name not in SPECTRA:
        raise ConfigError(f"wave.spectrum = {spectrum_name!r}; accepted here: "
                          f"{', '.join(SPECTRA)}")
    if significant_height is None or not (float(significant_height) > 0):
        raise ConfigError(f"wave.significant_height = {significant_height}; accepted: > 0 m")
    if (peak_period is None) == (energy_period is None):
        raise ConfigError("state exactly one of wave.peak_period and wave.energy_period [s]")
    for key, v in (("wave.peak_period", peak_period), ("wave.energy_period", energy_period)):
        if v is not None and not (math.isfinite(float(v)) and float(v) > 0):
            raise ConfigError(f"{key} = {v}; accepted: > 0 s")
    if spectrum_name == "jonswap":
        lo, hi = GAMMA_RANGE
        if gamma is None or not (lo <= float(gamma) <= hi):
            raise ConfigError(f"wave.gamma = {gamma}; accepted for wave.spectrum = 'jonswap':"
                              f" {lo:g} to {hi:g} (stated; no default rule)")
    elif gamma is not None:
        raise ConfigError("wave.gamma is a JONSWAP parameter; wave.spectrum = "
                          "'bretschneider' takes none")
    if peak_period is not None:
        return float(peak_period)
    return float(peak_period_from_energy_period(float(energy_period),
                                                1.0 if gamma is None else float(gamma)))
