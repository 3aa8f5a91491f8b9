"""Study kind ``moment_characteristic``: the aerodynamic moment of the box and its reduced forms (1)-(7)
(``docs/models.md#torques``).

For each side-face ratio ``k_s`` the kind tabulates, over α ∈ [0°, 180°], the moment
characteristics of :mod:`aerostab.analytic.moment` divided by ``|m0|`` (so they are
dimensionless and do not depend on the altitude or the spacecraft beyond ``k_s``):

- (1) the spatial characteristic at φ = 0 and φ = 45° (its two extremes in φ: the factor
  ``|sin φ| + |cos φ|`` runs from 1 to √2);
- (2) its average over φ, and (3) the sinusoidal fit ``a_nk sin α`` of (2);
- (5) the unperturbed part of the resonant decomposition, and (7) its fit ``m_nk sin α``;

with the fitted ``a_nk``, ``m_nk`` and the largest error of the approximation
``|sin φ| + |cos φ| ≈ 1 + |sin 2φ|/(1 + √2)`` behind (4)–(6). ``m0 < 0`` for a CP behind
the CM, so the curves are negative: the moment restores α toward 0.
"""

import functools
import math

import numpy as np

from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import Section, option

#: Table columns (besides k_s and alpha_deg) → (paper equation, legend text).
CURVES = {
    "moment_eq1_phi0": ("(1)", "(1), φ = 0"),
    "moment_eq1_phi45": ("(1)", "(1), φ = 45°"),
    "moment_eq2": ("(2)", "(2), averaged over φ"),
    "moment_eq3": ("(3)", "(3), a_nk sin α"),
    "moment_eq5": ("(5)", "(5), resonant: mean part"),
    "moment_eq7": ("(7)", "(7), m_nk sin α"),
}

OUTPUTS_DOC = """\
- `moment_characteristic.csv`: one row per (k_s, α): `k_s, alpha_deg, moment_eq1_phi0,
  moment_eq1_phi45, moment_eq2, moment_eq3, moment_eq5, moment_eq7` — the moment
  characteristics (1) at φ = 0 and φ = 45°, (2), (3), (5), (7) divided by |m0|
  (dimensionless; negative = restoring, since m0 < 0 for a CP behind the CM).
- `moment_coefficients.csv`: `k_s, a_nk, m_nk, fit_error_eq3, fit_error_eq7` (the largest
  |(3) − (2)| and |(7) − (5)| over α, in units of |m0|).
- `moment_characteristic.png`: one panel per k_s, the six curves against α.
- `summary.json`: `a_nk`, `m_nk` (objects keyed by k_s written as a string, e.g. `"3"`),
  `approx_max_error` (largest absolute error of `|sin φ| + |cos φ| ≈ 1 + |sin 2φ|/(1 + √2)`),
  `approx_max_error_phi_deg` (the first φ in [0°, 45°] where it occurs), `fit_max_error`
  (`{eq3, eq7}` keyed by k_s like `a_nk`).
"""


def _curves(alpha, k_s):
    """a_nk, m_nk and the six curves (divided by |m0|) for one k_s, compiled once per grid size."""
    from aerostab.analytic import moment

    m0 = -1.0  # the curves are M_α / |m0|
    a_nk, m_nk = moment.fit_coefficient_a_nk(k_s), moment.fit_coefficient_m_nk(k_s)
    curves = {
        "moment_eq1_phi0": moment.moment_spatial(alpha, 0.0, m0, k_s),
        "moment_eq1_phi45": moment.moment_spatial(alpha, math.pi / 4, m0, k_s),
        "moment_eq2": moment.moment_averaged(alpha, m0, k_s),
        "moment_eq3": moment.moment_sinusoidal(alpha, m0, a_nk),
        "moment_eq5": moment.moment_resonant_mean(alpha, m0, k_s),
        "moment_eq7": moment.moment_sinusoidal(alpha, m0, m_nk),
    }
    return a_nk, m_nk, curves


@functools.cache
def _compiled_curves():
    """:func:`_curves` compiled once per grid size (JAX is imported when a study runs, not when it is validated)."""
    import jax

    return jax.jit(_curves)


#: Largest side ratio k_s = l/b (a box 100 times longer than wide is a needle, not a CubeSat).
MAX_SIDE_RATIO = 100.0


def k_s_key(k_s: float) -> str:
    """How a k_s value names its entry in summary.json (``3.0`` → ``"3"``, ``2.5`` → ``"2.5"``)."""
    return f"{float(k_s):g}"


class MomentSection(Section):
    """Side-face ratios and the α grid of the moment characteristics."""

    k_s: list[float] = option(
        default_factory=lambda: [1.0, 2.0, 3.0],
        description="Side-face ratios k_s = l/b (1U: 1, 2U: 2, 3U: 3), one panel each.",
        range_text="each > 0, no repeats",
    )
    alpha_points: int = option(
        181, ge=3, le=100_001, description="Points of the α grid on [0°, 180°] (181: every degree)."
    )


class MomentCharacteristicKind(StudyKind):
    name = "moment_characteristic"
    description = "moment characteristics (1), (2), (3), (5), (7) over α for several k_s, fitted a_nk and m_nk"
    sections = {"moment": MomentSection}
    common_sections = ()
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        section = sections.get("moment")
        if section is None:
            return []
        issues = []
        if not section.k_s:
            issues.append(("moment.k_s", "must list at least one k_s, got []"))
        seen = set()
        for index, value in enumerate(section.k_s):
            if not math.isfinite(value) or not 0 < value <= MAX_SIDE_RATIO:
                issues.append(
                    (f"moment.k_s[{index}]", f"must be greater than 0 and at most {MAX_SIDE_RATIO:g}, got {value:g}")
                )
            elif k_s_key(value) in seen:
                issues.append((f"moment.k_s[{index}]", f"repeats an earlier k_s, got {value:g}"))
            seen.add(k_s_key(value))
        return issues

    def check_study(self, cases):
        return self.single_case_issues(cases, "list the k_s values in moment.k_s instead")

    def size_estimate(self, cases) -> SizeEstimate:
        """Rows of moment_characteristic.csv: one per (k_s, α)."""
        section = cases[0].study.moment
        return SizeEstimate(table_rows=float(len(section.k_s)) * section.alpha_points, drivers={"rows": "moment.k_s"})

    def run(self, cases, context: RunContext) -> KindOutputs:
        from aerostab.analytic import moment

        section = cases[0].study.moment
        alpha = np.linspace(0.0, math.pi, section.alpha_points)
        columns = {name: [] for name in ("k_s", "alpha_deg", *CURVES)}
        coefficients = {name: [] for name in ("k_s", "a_nk", "m_nk", "fit_error_eq3", "fit_error_eq7")}
        a_nk, m_nk, fit_max_error = {}, {}, {}
        for k_s in section.k_s:
            a, m, curves = _compiled_curves()(alpha, float(k_s))
            a, m = float(a), float(m)
            curves = {name: np.asarray(values, dtype=float) + 0.0 for name, values in curves.items()}  # no -0
            columns["k_s"].append(np.full(alpha.shape, float(k_s)))
            columns["alpha_deg"].append(np.rad2deg(alpha))
            for name, values in curves.items():
                columns[name].append(values)
            errors = {
                "eq3": float(np.max(np.abs(curves["moment_eq3"] - curves["moment_eq2"]))),
                "eq7": float(np.max(np.abs(curves["moment_eq7"] - curves["moment_eq5"]))),
            }
            key = k_s_key(k_s)
            a_nk[key], m_nk[key], fit_max_error[key] = a, m, errors
            for name, value in (("k_s", k_s), ("a_nk", a), ("m_nk", m)):
                coefficients[name].append(value)
            coefficients["fit_error_eq3"].append(errors["eq3"])
            coefficients["fit_error_eq7"].append(errors["eq7"])
        max_error, phi = moment.approximation_max_error()
        summary = dict(
            a_nk=a_nk,
            m_nk=m_nk,
            approx_max_error=float(max_error),
            approx_max_error_phi_deg=math.degrees(float(phi)),
            fit_max_error=fit_max_error,
        )
        table = {name: np.concatenate(parts) for name, parts in columns.items()}
        coefficient_table = {name: np.asarray(values, dtype=float) for name, values in coefficients.items()}
        return KindOutputs(
            summary=summary,
            tables={"moment_characteristic.csv": table, "moment_coefficients.csv": coefficient_table},
            arrays={**table, **{f"coefficient_{name}": values for name, values in coefficient_table.items()}},
        )

    def plot(self, results_dir):
        from aerostab.plotting.moment_characteristic import plot_moment_characteristic

        return [plot_moment_characteristic(results_dir)]
