"""Fit the shipped table's radiation kernel offline and store it beside the table
(gyrowave/data/hydro_default.radiation.json; gyrowave/hydro/shipped_fit.py reads it).

    python tools/make_radiation_fit.py

Run it after the shipped table or the fit changes; tests/test_radiation.py fails while the
stored fit is not the fit of the table as shipped.
"""

import json

import numpy as np

from gyrowave.hydro import radiation
from gyrowave.hydro.shipped_fit import SHIPPED, table_key
from gyrowave.hydro.table import default_table, radiation_a_inf


def main() -> None:
    table = default_table()
    a_inf = radiation_a_inf(table)
    cols = [np.asarray(getattr(table, c), dtype=np.float64)
            for c in ("omega", "added_mass", "radiation_damping")]
    fit = radiation.fit_radiation(*cols, a_inf)
    rec = {"description": "the radiation fit of the shipped table (gyrowave/hydro/"
                          "radiation.py, its defaults), made by tools/make_radiation_fit.py",
           "table_sha256": table_key(*cols, a_inf), **radiation.fit_record(fit)}
    SHIPPED.write_text(json.dumps(rec, indent=1) + "\n")
    print(f"order {fit.order}, R^2(A) {fit.r2_added_mass:.5f}, R^2(B) {fit.r2_damping:.5f} "
          f"-> {SHIPPED}")


if __name__ == "__main__":
    main()
