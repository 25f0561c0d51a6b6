"""The boundary element method: a particle's sub-particle stress from its contact forces.

- :mod:`.boundary`: the BEM shapes (:class:`Spheropolygon`, the dilated polygon; :class:`Disk`)
  and their elements (:class:`Boundary`); :func:`boundary_of` turns a shape template
  (:class:`pybsem.shapes.Shape`) into one;
- :mod:`.kernels` (Kelvin kernels), :mod:`.assembly` (matrices), :mod:`.regularise`
  (pure-traction regularisation);
- :mod:`.coupling`: contact forces to element tractions;
- :mod:`.solver`: :class:`~pybsem.bem.solver.StressSolver`, with :mod:`.imbalance`,
  :mod:`.memory` and :mod:`.points` (where the stress is defined and trusted);
- :mod:`.loads`, :mod:`.contact_models`, :mod:`.arcs`, :mod:`.arc_strips`: the ``point``
  and ``hertz`` load models (``docs/bem.md``, section 10).

See ``docs/bem.md``.
"""

from .boundary import Boundary, Disk, Spheropolygon, boundary_of

__all__ = ["Boundary", "Disk", "Spheropolygon", "boundary_of"]
