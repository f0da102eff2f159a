"""Irregular seas: wave spectra (:mod:`.spectra`) and their discretisation into periodic
records of elevation and pitch excitation (:mod:`.records`).

Frequencies are angular, omega [rad/s], everywhere in this package (the hydrodynamic table
and ``wave.omega`` are); spectral densities are S(omega) [m^2 s/rad]. The IEC TS 62600
texts and MHKiT state them in f [Hz] and S(f) [m^2/Hz]: S(omega) = S(f) / (2 pi) at
f = omega / (2 pi), and the moments convert as m_n(omega) = (2 pi)^n m_n(f).

This subpackage imports JAX; ``import gyrowave`` does not import it (it is not re-exported).
"""
