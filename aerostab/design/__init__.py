"""Design through the simulator: the design variables, α_max as a function of the design with its
Jacobian on common random numbers, the smoothed requirement, the optimiser and its verification.

Modules, lowest first: :mod:`~aerostab.design.variables` (names and units, no JAX),
:mod:`~aerostab.design.problem` (α_max and its forward-mode Jacobian over a fixed sample),
:mod:`~aerostab.design.requirement` (the probability, its smoothed surrogate and their
gradients), :mod:`~aerostab.design.bounded` (the bounded optax steps both searches share),
:mod:`~aerostab.design.optimiser` (the constrained search with optax),
:mod:`~aerostab.design.verification` (the plain Monte Carlo certificate) and
:mod:`~aerostab.design.cyclogram` (the B-dot cyclogram by gradients through the closed loop). The
methods and their measurements: ``docs/design.md``, ``docs/cyclogram-synthesis.md``.
"""
