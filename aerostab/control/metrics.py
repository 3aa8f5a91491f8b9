"""Detumbling metrics on recorded rates (numpy post-processing of
:class:`aerostab.detumbling.DetumblingResult`; ``docs/models.md#magnetic-control``).

Both functions take arrays whose last axis is the record axis, with any leading axes
(realisations, cases): ``time_s`` ``(..., n)`` or ``(n,)`` and ``rate_deg_s`` ``(..., n)``.

- :func:`damping_time_s` — the first record time after which ``|ω|`` stays below a threshold
  for the rest of the run (NaN if the last record is not below it). On records spaced by a
  cycle period (or ``record_every_cycles`` periods) it is exact to that spacing: the rate is
  only known at the records.
- :func:`spun_up` — whether the rate grew beyond the initial rate by a margin. B-dot with a
  well-chosen cyclogram only removes energy; a wrongly chosen one (too long an interval at a
  high rate) pumps it in. The default margin is
  :data:`DEFAULT_SPIN_UP_RELATIVE_MARGIN` = 5 % of the initial rate: torque-free, ``|ω|`` of a
  dynamically symmetric body (``J_y = J_z``, the paper's presets) is constant, and the
  aerodynamic and gravity-gradient torques change a tumbling rate of 10…90 °/s by far less
  than 5 % over three orbits, so a 5 % rise is the controller's doing. (For an asymmetric body
  ``|ω|`` oscillates torque-free between bounds set by the inertia ratios; raise the margin
  there, or add ``absolute_margin_deg_s`` at low rates where the B-dot noise floor dominates.)
"""

import numpy as np

#: Default relative margin of :func:`spun_up`: the rate must exceed the initial one by 5 %.
DEFAULT_SPIN_UP_RELATIVE_MARGIN = 0.05


def damping_time_s(time_s, rate_deg_s, threshold_deg_s):
    """First record time after which the rate stays below ``threshold_deg_s`` [s]; NaN if never.

    Args:
        time_s: record times [s], ``(n,)`` or broadcastable to ``rate_deg_s``.
        rate_deg_s: ``|ω|`` [°/s] at the records, ``(..., n)``.
        threshold_deg_s: the threshold [°/s], a scalar or an array of the leading shape.

    Returns:
        ``(...)`` float array: ``time_s[j]`` for the smallest j with ``rate[j:] < threshold``
        (``time_s[0]`` if the rate starts below it), NaN where the last record is not below it
        (a NaN rate counts as not below).
    """
    rate = np.asarray(rate_deg_s, dtype=float)
    time = np.broadcast_to(np.asarray(time_s, dtype=float), rate.shape)
    threshold = np.asarray(threshold_deg_s, dtype=float)[..., None]
    not_below = ~(rate < threshold)
    n = rate.shape[-1]
    any_not_below = np.any(not_below, axis=-1)
    last_not_below = n - 1 - np.argmax(not_below[..., ::-1], axis=-1)
    first_settled = np.where(any_not_below, last_not_below + 1, 0)
    settled = first_settled < n
    picked = np.take_along_axis(time, np.minimum(first_settled, n - 1)[..., None], axis=-1)[..., 0]
    return np.where(settled, picked, np.nan)


def spun_up(
    rate_deg_s,
    *,
    relative_margin=DEFAULT_SPIN_UP_RELATIVE_MARGIN,
    absolute_margin_deg_s=0.0,
    use_running_max=False,
):
    """True where the rate rose above the initial rate by the margin (module docstring).

    Spun up: ``r_end > (1 + relative_margin)·r_0 + absolute_margin_deg_s``, with ``r_end`` the
    last record (default) or, with ``use_running_max``, the largest record after the first (a
    transient spin-up that was later damped counts too).

    Args:
        rate_deg_s: ``|ω|`` [°/s] at the records, ``(..., n)``, n ≥ 2.

    Returns:
        ``(...)`` bool array (False where the rates are NaN: see ``DetumblingResult.failed``).
    """
    rate = np.asarray(rate_deg_s, dtype=float)
    if rate.shape[-1] < 2:
        raise ValueError(f"spun_up needs at least two records, got shape {rate.shape}")
    reference = np.max(rate[..., 1:], axis=-1) if use_running_max else rate[..., -1]
    return reference > (1.0 + relative_margin) * rate[..., 0] + absolute_margin_deg_s
