"""Study kind ``alpha_max_cdf``: distribution of α_max, spatial Monte Carlo against law (11)/(12).

Per case (docs/models.md#monte-carlo-conventions, #analytic-laws; paper Fig. 3):

1. the attitude model of the case (:func:`aerostab.study.build.build_model`) and the tip-off
   dispersion of ``initial.rates`` (normal: :class:`~aerostab.montecarlo.NormalRates` with the
   given 3σ; rayleigh: :class:`~aerostab.montecarlo.RayleighRates`; uniform:
   :class:`~aerostab.montecarlo.UniformRates`; fixed: :class:`~aerostab.montecarlo.FixedRates`; tumbling:
   :class:`~aerostab.montecarlo.dispersions.MagnitudeRates`)
   in the section's frame, α0 in the fixed plane ``initial.plane_angle_deg``;
2. :func:`aerostab.montecarlo.run_ensemble` over ``montecarlo.realisations`` realisations
   (seed ``montecarlo.seed``, chunks of ``montecarlo.chunk_size``, kept in the checkpoint's chunk
   files, which ``--resume`` continues from; the chunks run as tasks of ``--cluster`` when given,
   :mod:`aerostab.cluster`, several cases at once there);
3. the planar law of ``analytic.law`` for the case: ``a = m0·a_nk`` with
   ``m0 = −Δx c0 S q(H)/J_n`` (q of the circular orbit at the case altitude, atmosphere at
   rest as in the paper's analysis), ``c = 3(J_n − J_x)ω_orb²/(2J_n)`` when the
   gravity-gradient torque acts, else 0. For ``rayleigh`` (11) the scale is the section's σ
   for a Rayleigh tip-off, and ``σ = 3σ_y/3`` for a normal one (independent normal ω_y, ω_z of
   equal σ have a Rayleigh(σ) magnitude; ``3σ_y = 3σ_z`` is then required); for ``uniform``
   (12) the bound is ``max_deg_s`` of a uniform tip-off.
   For ``half_normal`` — the planar limit, where the comparison is exact — the tip-off is a
   normal pitch rate ``ω_z ~ N(0, σ²)`` about body z (``3σ_x = 3σ_y = 0``, α0 in the orbit
   plane, aerodynamic torque only, atmosphere at rest, no decay). The motion then stays in
   the orbit plane with the flow in the body x–y plane, where moment (1) has ``φ = 90°``
   (``|sin φ| + |cos φ| = 1``): ``α̈ = M(α) = m0 (|cos α| + k_s sin α) sin α`` with
   ``m0 = −Δx c0 S q/J_z`` (exact, not the sinusoidal fit). The energy integral
   ``α̇²/2 − ∫_{α0}^{α} M = α̇0²/2`` gives the first turning point from
   ``α̇0²/2 = W(α_max)``, ``W(A) = −∫_{α0}^{A} M dα``
   ``= −m0 [G(A) − G(α0) + k_s (S(A) − S(α0))]``, ``S(α) = α/2 − sin 2α/4``,
   ``G(α) = sin²α/2`` (α ≤ π/2), ``1 − sin²α/2`` (α > π/2). W increases on [α0, π] (m0 < 0),
   so ``α_max ≤ A ⇔ |α̇0| ≤ sqrt(2W(A))``, and with ``|α̇0|`` half-normal(σ),
   ``F(A) = P(|α̇0| ≤ r) = erf(r/(σ√2)) = erf(sqrt(W(A))/σ)`` (0 below α0); ``1 − F(π)`` is
   the probability of turning over. The sign of α̇0 does not matter (the moment is odd in α).
4. statistics of α_max over the realisations that did not fail: quantiles, the sup distance
   to the analytic CDF on α < 180° (the law is defective: ``F(π) < 1`` is the probability of
   not tumbling), the tumbling fraction (α_max ≥ ``analytic.tumbling_threshold_deg``)
   beside the analytic ``1 − F(π)``, and ``P(α_max ≤ α*)`` with a Clopper–Pearson interval.

Steps 2 and 4 (the ensembles, the statistics, the files) are :mod:`aerostab.study.kinds.alpha_max_cdf_run`.
"""

import functools
import math
from typing import Literal

import numpy as np

from aerostab.study.errors import format_value
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.limits import SizeEstimate, padded
from aerostab.study.schema import Section, option

QUANTILES = ("0.5", "0.9", "0.95", "0.99")
#: α grid of alpha_max_cdf_curves.csv [deg].
CURVE_GRID_DEG = np.linspace(0.0, 180.0, 721)
DKW_CONFIDENCE = 0.95

#: Driver memory per realisation [bytes]: the schedule (16), one case's sorted α_max in degrees and
#: radians (16) and failed flags (1) for the statistics; the samples stay in the chunk files
#: (benchmarks/results/large_ensemble.md measured 26 bytes per realisation from 10⁵ to 10⁷).
SAMPLE_BYTES = 32
#: Working memory of one lane of a chunk [bytes] (aerostab.montecarlo.ensemble.BYTES_PER_REALISATION).
CHUNK_BYTES_PER_LANE = 8 * 4 * 214
#: Most lanes of a chunk when montecarlo.chunk_size is not given (aerostab.montecarlo.ensemble.DEFAULT_MAX_CHUNK_SIZE;
#: its batches are 256 lanes per device on a CPU: the memory estimate is an upper bound).
DEFAULT_CHUNK_LANES = 4096


@functools.cache
def _planar_cdfs():
    """Laws (11) and (12), compiled once (JAX is imported when a study runs, not when it is validated)."""
    import jax

    from aerostab.analytic.planar import rayleigh_cdf, uniform_cdf

    return jax.jit(rayleigh_cdf), jax.jit(uniform_cdf)


OUTPUTS_DOC = """\
- `samples.npz`: `alpha_max_deg` [n_cases, n_realisations] (NaN for a failed realisation),
  `case_labels`, `initial_rates_deg_s` [n_cases, n_realisations, 3] (the sampled tip-off rates,
  relative to `initial.rates.frame`), `failed` [n_cases, n_realisations].
- `alpha_max_cdf_cases.csv`: one row per case: `label, realisations, failed, q50_deg, q90_deg,
  q95_deg, q99_deg, ks_distance, tumbling_fraction, analytic_tumbling_fraction, alpha_star_deg,
  p_below, p_below_ci_low, p_below_ci_high, a_per_s2, c_per_s2, sigma_deg_s, rate_max_deg_s`.
- `alpha_max_cdf_curves.csv`: `label, alpha_deg, analytic_cdf, empirical_cdf, dkw_low, dkw_high`
  on α = 0…180° (0.25° steps), one block per case; the empirical CDF counts every
  non-failed realisation, the band is the 95 % Dvoretzky–Kiefer–Wolfowitz band.
- `alpha_max_cdf.png`: the analytic law (curve "1") and the empirical CDFs with their DKW bands
  (paper Fig. 3), the legend giving each case's sup distance.
- `summary.json`: `cases`: a list of `{label, realisations, failed, alpha_max_deg_quantiles:
  {"0.5", "0.9", "0.95", "0.99"}, alpha_max_deg_quantile_ci (95 % order-statistic intervals),
  ks_distance (sup distance on α < 180°, taken below `analytic.tumbling_threshold_deg` because a spatial
  turn-over peaks just short of 180°; null without an analytic law), tumbling_fraction
  (with tumbling_fraction_ci), analytic_tumbling_fraction (1 − F(180°)), analytic_law,
  analytic: {a_per_s2, c_per_s2, sigma_deg_s | rate_max_deg_s}, p_below: {alpha_deg, p,
  ci_low, ci_high}}`.
"""


class AnalyticSection(Section):
    """The planar law the Monte Carlo is compared with, and the thresholds of the statistics."""

    law: Literal["rayleigh", "uniform", "half_normal", "none"] = option(
        "rayleigh",
        description="Law (11) (Rayleigh |α̇0|: rates law rayleigh, or normal with 3σ_y = 3σ_z), "
        "(12) (uniform |α̇0|: rates law uniform), half_normal (the exact planar limit: normal pitch "
        "rate about body z only, aerodynamic torque only, see the kind's docstring), or none.",
    )
    alpha_star_deg: float = option(30.0, gt=0, le=180, description="α* of the reported P(α_max ≤ α*).")
    tumbling_threshold_deg: float = option(
        175.0, gt=0, le=180, description="A realisation with α_max at or above this counts as tumbling."
    )


def analytic_law(study) -> dict | None:
    """Coefficients of the planar law of a case and its CDF (a callable of α_max [rad]); None for law none."""
    from aerostab.analytic.moment import fit_coefficient_a_nk, moment_coefficient_m0
    from aerostab.analytic.planar import coefficient_c
    from aerostab.study.build import box_parameters, orbit_flow

    law = study.analytic.law
    if law == "none":
        return None
    box = box_parameters(study.spacecraft)
    flow = orbit_flow(study)
    q = float(flow["dynamic_pressure_Pa"][0])
    m0 = moment_coefficient_m0(
        box["cp_offset_m"], box["drag_coefficient"], box["reference_area_m2"], box["transverse_inertia_kg_m2"], q
    )
    a = float(m0 * float(fit_coefficient_a_nk(box["side_ratio"])))
    c = 0.0
    if "gravity_gradient" in study.environment.torques:
        c = float(
            coefficient_c(box["inertia_x_kg_m2"], box["transverse_inertia_kg_m2"], float(flow["orbital_rate_rad_s"][0]))
        )
    alpha0 = math.radians(study.initial.alpha0_deg)
    rates = study.initial.rates
    info = dict(a_per_s2=a, c_per_s2=c, dynamic_pressure_Pa=q)
    if law == "half_normal":
        j_z = float(box["inertia_kg_m2"][2, 2])
        m0_z = float(
            moment_coefficient_m0(box["cp_offset_m"], box["drag_coefficient"], box["reference_area_m2"], j_z, q)
        )
        sigma_deg_s = rates.three_sigma_deg_s.z / 3.0
        info = dict(m0_per_s2=m0_z, dynamic_pressure_Pa=q, sigma_deg_s=sigma_deg_s)
        info["cdf"] = functools.partial(
            half_normal_cdf, m0=m0_z, k_s=box["side_ratio"], alpha0=alpha0, sigma=math.radians(sigma_deg_s)
        )
        return info
    if law == "rayleigh":
        sigma_deg_s = rates.three_sigma_deg_s.y / 3.0 if rates.law == "normal" else rates.sigma_deg_s
        sigma = math.radians(sigma_deg_s)
        info["sigma_deg_s"] = sigma_deg_s

        def cdf(alpha_rad):
            return np.asarray(_planar_cdfs()[0](np.asarray(alpha_rad, dtype=float), a, c, alpha0, sigma))

    else:
        rate_max = math.radians(rates.max_deg_s)
        info["rate_max_deg_s"] = rates.max_deg_s

        def cdf(alpha_rad):
            return np.asarray(_planar_cdfs()[1](np.asarray(alpha_rad, dtype=float), a, c, alpha0, rate_max))

    info["cdf"] = cdf
    return info


def planar_work(alpha_rad, m0, k_s, alpha0):
    """``W(A) = −∫_{α0}^{A} m0 (|cos α| + k_s sin α) sin α dα`` [1/s²] (moment (1) at φ = 90°), 0 below α0."""
    alpha = np.minimum(np.asarray(alpha_rad, dtype=float), math.pi)

    def g(x):
        s2 = np.sin(x) ** 2 / 2.0
        return np.where(x <= math.pi / 2, s2, 1.0 - s2)

    def s(x):
        return x / 2.0 - np.sin(2.0 * x) / 4.0

    work = -m0 * (g(alpha) - g(alpha0) + k_s * (s(alpha) - s(alpha0)))
    return np.where(alpha >= alpha0, np.maximum(work, 0.0), 0.0)


def half_normal_cdf(alpha_rad, *, m0, k_s, alpha0, sigma):
    """Planar-limit CDF of α_max for a half-normal(σ) ``|α̇0|``: ``erf(sqrt(W(A))/σ)`` (see the module docstring)."""
    return np.asarray(
        [math.erf(v) for v in np.ravel(np.sqrt(planar_work(alpha_rad, m0, k_s, alpha0)) / sigma)]
    ).reshape(np.shape(alpha_rad))


def case_fingerprint(study) -> dict:
    """The case's values (JSON-able): the checkpoint stores them by dotted key with their hash, so that
    ``--resume`` of a changed study names the keys that differ."""
    return study.model_dump(mode="json")


def _planar_issues(sections) -> list[tuple[str, str]]:
    """What the planar limit (analytic law half_normal) requires of the other sections."""
    issues = []
    initial, environment, orbit = sections.get("initial"), sections.get("environment"), sections.get("orbit")
    need = "the planar limit (analytic.law half_normal) needs"
    if initial is not None:
        rates = initial.rates
        if rates.law != "normal":
            issues.append(("initial.rates.law", f"{need} 'normal', got {format_value(rates.law)}"))
        else:
            s = rates.three_sigma_deg_s
            for axis in ("x", "y"):
                if getattr(s, axis) != 0:
                    issues.append(
                        (f"initial.rates.three_sigma_deg_s.{axis}", f"{need} 0, got {format_value(getattr(s, axis))}")
                    )
            if not s.z > 0:
                issues.append(("initial.rates.three_sigma_deg_s.z", f"{need} a value greater than 0, got 0"))
        if initial.plane_angle_deg != 0:
            issues.append(("initial.plane_angle_deg", f"{need} 0, got {format_value(initial.plane_angle_deg)}"))
    if environment is not None:
        if environment.torques != ["aerodynamic"]:
            issues.append(("environment.torques", f"{need} [aerodynamic], got {environment.torques}"))
        if environment.corotation:
            issues.append(("environment.corotation", f"{need} false, got true"))
    if orbit is not None and orbit.decay:
        issues.append(("orbit.decay", f"{need} false, got true"))
    return issues


class AlphaMaxCdfKind(StudyKind):
    name = "alpha_max_cdf"
    description = "distribution of α_max: spatial Monte Carlo of the tip-off against the planar laws (11), (12)"
    sections = {"analytic": AnalyticSection}
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        issues = []
        initial, analytic = sections.get("initial"), sections.get("analytic")
        if initial is None or analytic is None:
            return issues
        rates, law = initial.rates, analytic.law
        if law == "rayleigh":
            if rates.law == "normal":
                s = rates.three_sigma_deg_s
                if s.y != s.z:
                    issues.append(
                        (
                            "initial.rates.three_sigma_deg_s.z",
                            "law (11) needs a Rayleigh transverse rate: 3σ_y and 3σ_z must be equal, "
                            f"got y = {format_value(s.y)}, z = {format_value(s.z)}",
                        )
                    )
                elif s.y <= 0:
                    issues.append(("initial.rates.three_sigma_deg_s.y", "must be greater than 0 for law (11), got 0"))
            elif rates.law == "rayleigh":
                if rates.sigma_deg_s <= 0:
                    issues.append(("initial.rates.sigma_deg_s", "must be greater than 0 for law (11), got 0"))
            else:
                issues.append(
                    (
                        "analytic.law",
                        f"'rayleigh' needs initial.rates.law normal or rayleigh, got {format_value(rates.law)}",
                    )
                )
        elif law == "half_normal":
            issues += _planar_issues(sections)
        elif law == "uniform":
            if rates.law != "uniform":
                issues.append(
                    ("analytic.law", f"'uniform' needs initial.rates.law uniform, got {format_value(rates.law)}")
                )
            elif rates.max_deg_s <= 0:
                issues.append(("initial.rates.max_deg_s", "must be greater than 0 for law (12), got 0"))
        return issues

    def size_estimate(self, cases) -> SizeEstimate:
        """Lane-steps ``realisations × horizon/step`` (padded to whole chunks), the samples and one chunk's states."""
        total = SizeEstimate(
            drivers={"work": "montecarlo.realisations", "memory": "montecarlo.realisations", "rows": "cases"}
        )
        for case in cases:
            study = case.study
            montecarlo, simulation = study.montecarlo, study.simulation
            lanes = padded(montecarlo.realisations, montecarlo.chunk_size)
            steps = math.ceil(simulation.horizon_s / simulation.step_s)
            chunk = montecarlo.chunk_size or min(montecarlo.realisations, DEFAULT_CHUNK_LANES)
            total += SizeEstimate(
                lane_steps=float(lanes) * steps,
                memory_bytes=float(montecarlo.realisations) * SAMPLE_BYTES + float(chunk) * CHUNK_BYTES_PER_LANE,
                table_rows=len(CURVE_GRID_DEG) + 1,
            )
        return total

    def run(self, cases, context: RunContext) -> KindOutputs:
        if context.resume:  # every case's checkpoint checked before any case runs
            from aerostab.montecarlo.checkpoints import check_resumable

            for index, case in enumerate(cases):
                check_resumable(context.checkpoint_dir / str(index), case_fingerprint(case.study))
        from aerostab.study.kinds.alpha_max_cdf_run import kind_outputs, run_cases

        per_case = run_cases(cases, context)
        return kind_outputs([case.label for case in cases], per_case, [case.study for case in cases], context.final_dir)

    def plot(self, results_dir):
        from aerostab.plotting.alpha_max_cdf import plot_alpha_max_cdf

        return [plot_alpha_max_cdf(results_dir)]
