"""The DEM half of the stability matrix: ``python -m pybsem.validate stability
--part dem`` measures every case on the LAMMPS plugin (through ``pybsem.lammps_plugin``,
so ``BSEM_PLUGIN`` or the installed plugin) and on the reference DEM (``pybsem.dem``),
writes ``OUT/figures/stability_dem_rows.csv``, the figures ``OUT/figures/stability_dem_*.png``
and the ``## DEM`` section of ``OUT/stability.md`` (only that section is replaced).

Cases (``--cases``, comma separated; default all):

- ``kn``: kn from 1e6 to 1e11 N/m at dt = 1e-5 s, guarded (default dt_safety) and unguarded
  (dt_safety raised): where a collision gains energy, and what the guard says.
- ``dt``: rebound velocity and energy error of a collision against dt (halved), the order.
- ``mass``: a light particle (1:1000) squeezed by a heavy one: the largest stable dt
  against the guard's (which uses m_min) and against the linearised prediction.
- ``parallel``: near-parallel edges at angles 0, +-1e-6, +-1e-3 rad: force and torque.
- ``corner``: a vertex sliding over a corner: force along the path (plugin, v2, v1).
- ``overlap``: delta/a -> 1 and beyond: the warning, then the core error.
- ``fast``: large displacement per step: overlap, error, tunnelling.
- ``quasistatic``: steps to the quasi-static criteria against the damping (plugin's
  ``inputs/uniaxial.in`` at 4 x 3 octagons, and the reference's ``uniaxial_scene``).

Each case runs in its own process (``spawn``) with a timeout, so a crash or a hang is
recorded as such. Every function ``case_*`` returns a dict (title, columns, rows, notes,
figure data) and is what ``tests/test_stability_dem.py`` calls, with smaller parameters.

This module is the entry point; the parts are in :mod:`pybsem.validate.dem_matrix`:
``scenes`` (material, shapes, the two drivers), ``cases_collision`` (kn, dt, fast),
``cases_contact`` (mass, parallel, corner, overlap), ``cases_quasistatic``, ``runner``
(process isolation, CSV, :func:`run`), ``figures`` and ``report`` (the markdown section).
"""

from .dem_matrix.cases_collision import case_dt, case_fast, case_kn, collision_parts, exact_rebound_disks
from .dem_matrix.cases_contact import (case_corner, case_mass, case_overlap, case_parallel, column_scene,
                            predicted_factor)
from .dem_matrix.cases_quasistatic import case_quasistatic, uniaxial_drag_keyword
from .dem_matrix.report import markdown, write_section
from .dem_matrix.runner import FUNCS, QUICK, run, run_isolated, write_csv
from .dem_matrix.scenes import (CASES, KN, KT, MU, RHO, PluginScene, RefScene, SimError, codes,
                     plugin_available)

__all__ = ["CASES", "FUNCS", "KN", "KT", "MU", "QUICK", "RHO", "PluginScene", "RefScene",
           "SimError", "case_corner", "case_dt", "case_fast", "case_kn", "case_mass",
           "case_overlap", "case_parallel", "case_quasistatic", "codes", "collision_parts",
           "column_scene", "exact_rebound_disks", "markdown", "plugin_available",
           "predicted_factor", "run", "run_isolated", "uniaxial_drag_keyword", "write_csv",
           "write_section"]

