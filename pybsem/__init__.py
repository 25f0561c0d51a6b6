"""pybsem: the boundary-spheropolygon element method (BSEM).

A 2D spheropolygon DEM (LAMMPS plugin, ``pybsem.dem`` reference) gives each particle's
contact forces; a boundary element method turns them into the sub-particle stress field.

The top-level names are loaded on first use, so ``import pybsem`` stays light:

- :class:`Spheropolygon`, :class:`Disk` (``pybsem.bem.boundary``): BEM shapes and their
  boundaries;
- :class:`StressSolver` (``pybsem.bem.solver``), :func:`principal_stresses`
  (``pybsem.frames``).
"""

__version__ = "0.1.0"

__all__ = ["Spheropolygon", "Disk", "StressSolver", "principal_stresses", "__version__"]

_LAZY = {
    "Spheropolygon": "bem.boundary",
    "Disk": "bem.boundary",
    "StressSolver": "bem.solver",
    "principal_stresses": "frames",
}


def __getattr__(name):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'pybsem' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + [n for n in _LAZY if n not in globals()])
