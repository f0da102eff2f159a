"""Hydrodynamics of the hull: the pitch table and its interpolation (:mod:`.table`), the
Capytaine computation (:mod:`.bem`, on the hull of :mod:`.hull`, its datasets in
:mod:`.dataset`), mesh convergence (:mod:`.convergence`) and the radiation kernel's
state-space fit (:mod:`.radiation`). Importing the package imports none of them.
"""
