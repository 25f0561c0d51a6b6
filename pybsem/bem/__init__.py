"""The BEM core: Kelvin kernels (:mod:`.kernels`), matrix assembly (:mod:`.assembly`) and
the pure-traction regularisation (:mod:`.regularise`). See ``docs/bem.md``."""
