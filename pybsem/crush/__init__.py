"""Crushing experiments driven through LAMMPS (docs/breakage.md).

:mod:`.single`: the single-particle test (a disk between a fixed floor and a force-driven
bar, load levels until it breaks); :mod:`.fragments`: a broken particle replaced by its two
fragments in the running LAMMPS. Command line: ``python -m pybsem.crush --help``.
"""
