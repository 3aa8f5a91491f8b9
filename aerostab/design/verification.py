"""Verification of a design by plain Monte Carlo: the exact indicator α_max < α*, an independent seed.

Gradients on a smoothed surrogate prove nothing by themselves. A design is certified by the
ensemble engine that every other study uses (:func:`aerostab.montecarlo.run_ensemble`: its own
compiled program, ``while_loop`` to the horizon, no tangents), on realisations drawn with a seed
of their own, counting ``α_max < α*`` exactly; failed realisations count as not meeting it.
The probability comes with its Clopper–Pearson 95 % interval; ``meets_requirement`` is
``P̂ ≥ p*`` (the interval says how sure that is).
"""

import numpy as np

from aerostab.design.problem import apply_design
from aerostab.design.variables import VARIABLES
from aerostab.montecarlo.driver import run_ensemble
from aerostab.montecarlo.statistics import clopper_pearson


def designed_model(model, tip_off, keys, values):
    """``(model, tip_off)`` at a concrete design ``values`` (study units)."""
    si = np.asarray([VARIABLES[key].to_si for key in keys]) * np.asarray(values, dtype=float)
    return apply_design(model, tip_off, tuple(keys), si)


def verify_design(
    model,
    tip_off,
    keys,
    values,
    *,
    alpha_star_deg: float,
    p_star: float,
    horizon_s: float,
    integrator,
    realisations: int,
    seed: int,
    progress: bool | None = None,
    executor=None,
) -> dict:
    """Plain Monte Carlo of the design ``values``: ``{realisations, seed, probability, ci_low, ci_high,
    meets_requirement, failed, alpha_max_deg_q95, wall_time_s}``. ``executor``: where its chunks run
    (``--cluster``; ``None``: in this process), the same bits either way."""
    designed, tip = designed_model(model, tip_off, keys, values)
    result = run_ensemble(
        designed, tip, int(seed), int(realisations), float(horizon_s), integrator, progress=progress, executor=executor
    )
    alpha = np.rad2deg(np.asarray(result.alpha_max_rad, dtype=float))
    failed = np.asarray(result.failed, dtype=bool)
    meets = ~failed & np.isfinite(alpha) & (alpha < alpha_star_deg)
    k, n = int(np.count_nonzero(meets)), int(meets.size)
    low, high = clopper_pearson(k, n)
    finite = alpha[~failed & np.isfinite(alpha)]
    return dict(
        realisations=n,
        seed=int(seed),
        probability=k / n,
        ci_low=low,
        ci_high=high,
        meets_requirement=bool(k / n >= p_star),
        failed=int(np.count_nonzero(failed)),
        alpha_max_deg_q95=float(np.quantile(finite, 0.95)) if finite.size else None,
        wall_time_s=float(result.wall_time_s),
    )
