from .bem.solver import *  # noqa: F401,F403  (old path of pybsem.bem.solver)
