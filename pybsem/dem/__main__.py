"""``python -m pybsem.dem``: the uniaxial test run to the quasi-static state (see uniaxial.main)."""

from .uniaxial import main

raise SystemExit(main())
