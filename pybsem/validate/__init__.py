"""Validation of the BEM against closed forms and a finite element reference.

``python -m pybsem.validate --help``; the report is ``docs/validation.md``.

- :mod:`pybsem.validate.oracles`: Hondros, Flamant and patch-test closed forms (numpy only,
  independent of the BEM code);
- :mod:`pybsem.validate.fem`: scikit-fem P2 reference for the Brazilian disk (``fem`` extra);
- :mod:`pybsem.validate.brazilian`: error against run time and DOF (paper figure 9), and
  the Flamant and patch cases;
- :mod:`pybsem.validate.stability_bem`: the BEM half of the stability matrix.
"""
