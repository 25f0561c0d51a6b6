"""pybsem.dem: the independent reference 2D spheropolygon DEM (``docs/contact-model.md``).

Written from ``docs/contact-model.md`` only (not from the C++ plugin), so that the test suite can
hold the LAMMPS plugin to it force by force. API and measured numbers:
``docs/reference-dem.md``.

    from pybsem.dem import Scene, uniaxial_scene, run_to_quasistatic
"""

from .geometry import KIND_EDGE, KIND_VERTEX, KIND_WALL, closest_feature_nb, closest_features
from .scene import CONTACT_DTYPE, WALL_IDS, ContactError, ForceResult, Scene
from .quasistatic import QuasiStaticResult, run_to_quasistatic
from .uniaxial import uniaxial_scene

__all__ = [
    "Scene",
    "ForceResult",
    "ContactError",
    "CONTACT_DTYPE",
    "WALL_IDS",
    "uniaxial_scene",
    "run_to_quasistatic",
    "QuasiStaticResult",
    "closest_features",
    "closest_feature_nb",
    "KIND_EDGE",
    "KIND_VERTEX",
    "KIND_WALL",
]
