"""The parts of the DEM stability matrix (:mod:`pybsem.validate.stability_dem` is the entry
point): ``scenes``, the cases (``cases_collision``, ``cases_contact``, ``cases_quasistatic``),
``runner``, ``figures`` and ``report``."""
