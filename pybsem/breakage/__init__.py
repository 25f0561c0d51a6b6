"""Particle breakage (docs/breakage.md): strengths, criteria, the splitter.

Modules: :mod:`.weibull` (strength with 2D area scaling, the fit of m), :mod:`.criteria`
(the characteristic stress of a particle under bem | average | octahedral | max-force and
the screening bound), :mod:`.splitter` (a crack line splits a spheropolygon into two
fragments with mass and momentum conserved).
"""

from .criteria import CRITERIA, characteristic_stress, love_weber, tensile_bound
from .splitter import Split, fragment_motion, split_shape
from .weibull import Deterministic, Weibull, fit_modulus

__all__ = ["CRITERIA", "characteristic_stress", "love_weber", "tensile_bound", "Split",
           "fragment_motion", "split_shape", "Deterministic", "Weibull", "fit_modulus"]
