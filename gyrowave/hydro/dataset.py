"""Capytaine datasets on disk and as gyrowave's pitch table.

NetCDF writing and reading (complex values split along a ``complex`` dimension and merged
back, without Capytaine for the reading), and the extraction of the head-wave pitch (and
roll) coefficients of a dataset as the columns of a :class:`~gyrowave.hydro.table.HydroTable`
(:func:`table_from_dataset`), with the phase convention stated in :mod:`gyrowave.hydro.bem`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .hull import PITCH, ROLL, import_capytaine

#: Keys of the dict returned by :func:`table_from_dataset`, in CSV order.
TABLE_KEYS = (
    "omega",
    "added_mass",
    "radiation_damping",
    "excitation_amplitude",
    "excitation_phase",
)


def _netcdf_safe_attrs(attrs):
    out = {}
    for key, value in attrs.items():
        if isinstance(value, bool | np.bool_):
            out[key] = int(value)
        elif isinstance(value, str | int | float | np.integer | np.floating):
            out[key] = value
        elif isinstance(value, list | tuple | np.ndarray) and all(
            isinstance(v, int | float | np.integer | np.floating) for v in np.ravel(value)
        ):
            out[key] = np.asarray(value)
        elif value is None:
            out[key] = "None"
        else:
            out[key] = str(value)
    return out


def write_netcdf(ds, path):
    """Write a Capytaine dataset to NetCDF.

    Complex variables are split along a new ``complex`` dimension
    (``re``/``im``) with :func:`capytaine.io.xarray.separate_complex_values`,
    the dof coordinates are stored as strings and non-serialisable attributes
    as strings (as :func:`capytaine.io.xarray.save_dataset_as_netcdf` does).

    Parameters
    ----------
    ds : xarray.Dataset
        Dataset as returned by :func:`gyrowave.hydro.bem.compute_dataset`.
    path : str or pathlib.Path
        Output file (``.nc``).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    import_capytaine()
    from capytaine.io.xarray import separate_complex_values

    path = Path(path)
    out = separate_complex_values(ds)
    out.attrs = _netcdf_safe_attrs(out.attrs)
    encoding = {}
    for name in ("radiating_dof", "influenced_dof"):
        if name in out.coords:
            out[name] = out[name].astype(str)
            encoding[name] = {"dtype": "U"}
    for name in list(out.variables):
        out[name].attrs = _netcdf_safe_attrs(out[name].attrs)
    out.to_netcdf(path, encoding=encoding)
    return path


def read_netcdf(path):
    """Read a NetCDF file written by :func:`write_netcdf` or by Capytaine.

    Parameters
    ----------
    path : str or pathlib.Path
        NetCDF file.

    Returns
    -------
    xarray.Dataset
        Dataset loaded in memory, complex values merged back
        (:func:`capytaine.io.xarray.merge_complex_values`).
    """
    import xarray as xr

    with xr.open_dataset(path) as opened:
        ds = opened.load()
    if "complex" in ds.coords or "complex" in ds.dims:
        ds = _merge_complex(ds)
    return ds


def _merge_complex(ds):
    """Merge re/im parts (along the ``complex`` dim) without requiring Capytaine."""
    ds = ds.copy()
    for name in list(ds.data_vars):
        da = ds[name]
        if "complex" in da.dims:
            labels = [str(v) for v in np.asarray(ds["complex"].values)]
            re = da.isel(complex=labels.index("re"))
            im = da.isel(complex=labels.index("im"))
            ds[name] = re + 1j * im
            ds[name].attrs = da.attrs
    if "complex" in ds.coords or "complex" in ds.variables:
        ds = ds.drop_vars("complex")
    return ds


def _as_str_list(values):
    out = []
    for v in np.asarray(values).ravel():
        out.append(v.decode() if isinstance(v, bytes) else str(v))
    return out


def _excitation(ds):
    """The excitation force of `ds`: ``excitation_force``, or Froude-Krylov plus
    diffraction."""
    if "excitation_force" in ds:
        return ds["excitation_force"]
    if "Froude_Krylov_force" in ds and "diffraction_force" in ds:
        return ds["Froude_Krylov_force"] + ds["diffraction_force"]
    raise ValueError(
        "dataset has no excitation: need 'excitation_force' or both "
        "'Froude_Krylov_force' and 'diffraction_force' (diffraction problem results)"
    )


def _pick_dof(da, dim):
    """`da` at the ``"Pitch"`` label of its dimension `dim`."""
    if dim not in da.dims:
        raise ValueError(f"variable '{da.name}' has no '{dim}' dimension")
    names = _as_str_list(da[dim].values)
    if PITCH not in names:
        raise ValueError(
            f"no '{PITCH}' dof in '{dim}' of '{da.name}' (available: {names})"
        )
    return da.isel({dim: names.index(PITCH)})


def _head_waves(F):
    """`F` at its wave direction closest to ``pi`` (head waves), if it has that dimension."""
    if "wave_direction" not in F.dims:
        return F
    beta = np.asarray(F["wave_direction"].values, dtype=float)
    dist = np.abs(np.angle(np.exp(1j * (beta - np.pi))))
    return F.isel(wave_direction=int(np.argmin(dist)))


def _to_1d(da, what):
    """`da` as a function of ``omega`` alone: its other (singleton) dimensions dropped."""
    extra = [d for d in da.dims if d != "omega"]
    for d in extra:
        if da.sizes[d] != 1:
            raise ValueError(
                f"cannot reduce '{what}' to a function of omega: dimension '{d}' has "
                f"{da.sizes[d]} values; select one first (e.g. ds.sel({d}=...))"
            )
        da = da.isel({d: 0})
    if "omega" not in da.dims:
        raise ValueError(f"'{what}' does not depend on 'omega'")
    return da


def table_from_dataset(ds):
    """Extract the pitch table from a Capytaine dataset.

    Accepts a dataset computed in memory
    (:func:`gyrowave.hydro.bem.compute_dataset`), one read back with
    :func:`read_netcdf` or any Capytaine NetCDF/Dataset (complex values
    already merged, or split along a ``complex`` dimension). The ``"Pitch"``
    radiating/influenced dof is selected, and the wave direction closest to
    ``pi`` (head waves, see :mod:`gyrowave.hydro.bem`). Other singleton
    dimensions (``rho``, ``g``, ``water_depth``, ...) are squeezed; a
    non-singleton extra dimension is an error.

    Parameters
    ----------
    ds : xarray.Dataset
        Capytaine dataset with ``added_mass``, ``radiation_damping`` and
        ``excitation_force`` (or ``Froude_Krylov_force`` + ``diffraction_force``).

    Returns
    -------
    dict of str -> numpy.ndarray
        1-D float arrays sorted by omega, keys :data:`TABLE_KEYS`:

        ``omega`` [rad/s]; ``added_mass`` A55 [kg m^2];
        ``radiation_damping`` B55 [N m s]; ``excitation_amplitude`` |F5|
        [N m per m of wave amplitude]; ``excitation_phase`` [rad], equal to
        ``-arg(F5)`` (Capytaine's ``exp(-i omega t)`` convention), wrapped to
        (-pi, pi], so that in a regular wave of amplitude ``a`` (crest at
        ``x = 0`` at ``t = 0``) the moment is
        ``M(t) = a * excitation_amplitude * cos(omega * t + excitation_phase)``.

    Raises
    ------
    ValueError
        If the dataset has no ``omega``, no ``"Pitch"`` dof, no radiation
        coefficients or no excitation force.
    """
    if "complex" in ds.dims or "complex" in ds.coords:
        ds = _merge_complex(ds)

    if "omega" not in ds.coords and "omega" not in ds.variables:
        raise ValueError("dataset has no 'omega' coordinate (angular frequency)")
    for name in ("added_mass", "radiation_damping"):
        if name not in ds:
            raise ValueError(f"dataset has no '{name}' variable (radiation problem results)")

    exc = _excitation(ds)
    A = _pick_dof(_pick_dof(ds["added_mass"], "radiating_dof"), "influenced_dof")
    B = _pick_dof(_pick_dof(ds["radiation_damping"], "radiating_dof"), "influenced_dof")
    F = _head_waves(_pick_dof(exc, "influenced_dof"))
    A, B, F = _to_1d(A, "added_mass"), _to_1d(B, "radiation_damping"), _to_1d(F, "excitation")
    omega = np.asarray(A["omega"].values, dtype=float)
    order = np.argsort(omega)
    a = np.real(np.asarray(A.values)).astype(float)
    b = np.real(np.asarray(B.values)).astype(float)
    # Align the excitation with A/B's omega (same coordinate in Capytaine datasets).
    F = F.sel(omega=A["omega"].values)
    f = np.asarray(F.values).astype(complex)
    out = {
        "omega": omega[order].copy(),
        "added_mass": a[order].copy(),
        "radiation_damping": b[order].copy(),
        "excitation_amplitude": np.abs(f)[order].astype(float),
        "excitation_phase": (-np.angle(f))[order].astype(float),
    }
    rad = _as_str_list(ds["added_mass"]["radiating_dof"].values)
    if ROLL in rad:
        for key, var in (("roll_added_mass", "added_mass"),
                         ("roll_radiation_damping", "radiation_damping")):
            da = _to_1d(ds[var].sel(radiating_dof=ROLL, influenced_dof=ROLL), var)
            out[key] = np.real(np.asarray(da.values)).astype(float)[order].copy()
    return out


def roll_excitation(ds):
    """Complex roll excitation ``F4(omega)`` of a dataset computed with ``roll=True``
    (Capytaine's convention, per metre of wave amplitude [N m/m]), head waves, sorted by
    omega; ``None`` if the dataset has no roll dof. Zero by symmetry in head waves (the
    hull and the incident wave are symmetric about the xOz plane, a roll moment is odd)."""
    exc = ds["excitation_force"] if "excitation_force" in ds else (
        ds["Froude_Krylov_force"] + ds["diffraction_force"])
    if ROLL not in _as_str_list(exc["influenced_dof"].values):
        return None
    F = exc.sel(influenced_dof=ROLL)
    F = _head_waves(F)
    F = F.squeeze()
    order = np.argsort(np.asarray(F["omega"].values, dtype=float))
    return np.atleast_1d(np.asarray(F.values).astype(complex))[order]
