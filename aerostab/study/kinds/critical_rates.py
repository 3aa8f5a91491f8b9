"""Study kind ``critical_rates``: the critical roll rates of the resonances versus altitude (paper Fig. 5;
``docs/models.md#resonances``).

For the study's spacecraft and each altitude H of the grid:
``q(H) = ρ(H) V(H)²/2`` (circular orbit, atmosphere at rest), ``m0 = −Δx c0 S q/J_n`` (1),
``m_nk`` fitted for ``k_s = l/b`` (7), ``ω_a = sqrt(−m0 m_nk)``, and the critical roll rates
``ω_xkr`` of the four relations (17) that the exciting power (18) selects, paper eqs.
(19)-(21) (:func:`aerostab.analytic.resonance.critical_roll_rates`). A roll rate ω_x near a
curve ω_xkr(H) at the altitude the satellite passes through brings the resonance — the
abrupt change of the amplitude of α in the paper's Fig. 4.

With ``critical.reference_roll_rate_deg_s`` the kind also reports where each curve crosses
that roll rate (linear interpolation on the altitude grid).
"""

import functools
import math

import numpy as np

from aerostab.study.cross_checks import grid_altitude_issues
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import (
    MAX_RATE_DEG_S,
    Section,
    ValuesOrRange,
    grid_size,
    grid_values,
    option,
)


@functools.cache
def _compiled():
    """``(m_nk(k_s), critical curves)`` compiled once (JAX is imported when a study runs, not when it is validated)."""
    import jax

    from aerostab.analytic import moment, resonance, spatial

    def curves(cp_offset_m, drag_coefficient, reference_area_m2, transverse_inertia_kg_m2, pressure, m_nk, jx):
        """ω_a(H) and the critical roll rates (19)-(21) [rad/s]."""
        m0 = moment.moment_coefficient_m0(
            cp_offset_m, drag_coefficient, reference_area_m2, transverse_inertia_kg_m2, pressure
        )
        omega_a = spatial.omega_a(m0, m_nk)
        return omega_a, resonance.critical_roll_rates(omega_a, jx)

    return jax.jit(moment.fit_coefficient_m_nk), jax.jit(curves)


def fitted_m_nk(side_ratio: float) -> float:
    """m_nk of the sinusoidal fit (7) for a box of side ratio k_s (paper eq. (7))."""
    return float(_compiled()[0](side_ratio))


def critical_curves(box: dict, pressure_Pa, m_nk: float, inertia_ratio_x: float):
    """ω_a and ω_xkr of each relation [rad/s] at the dynamic pressures ``pressure_Pa``, for a box_parameters dict."""
    return _compiled()[1](
        box["cp_offset_m"],
        box["drag_coefficient"],
        box["reference_area_m2"],
        box["transverse_inertia_kg_m2"],
        pressure_Pa,
        m_nk,
        inertia_ratio_x,
    )


#: Relation → the paper's equation for its critical rate.
EQUATION = {"omega=-4lambda": "(19)", "3omega=4lambda": "(19)", "omega=2lambda": "(20)", "omega=4lambda": "(21)"}

OUTPUTS_DOC = """\
- `critical_rates.csv`: one row per (altitude, relation): `altitude_km, dynamic_pressure_Pa,
  omega_a_deg_s, relation, omega_xkr_deg_s` (NaN where the relation cannot be met), and a
  `label` column first when the study has several cases (spacecraft). `relation` is one of
  `omega=-4lambda`, `3omega=4lambda` (both eq. (19)), `omega=2lambda` (20), `omega=4lambda` (21).
- `critical_rates_crossings.csv` (with `reference_roll_rate_deg_s`): `label, relation,
  altitude_km` where ω_xkr(H) equals the reference roll rate.
- `critical_rates.png`: ω_xkr against H, one curve per relation (those of (19) coincide),
  the reference roll rate as a horizontal line with its crossings marked.
- `summary.json`: `cases`: a list of `{altitude_km, relation, omega_xkr_deg_s}` (null where
  undefined; with several spacecraft each entry also has its `label`); `spacecraft`: per
  case `{label, inertia_ratio_x, k_s, m_nk}`; `crossings`: a list of `{label, relation,
  altitude_km}` (empty without a reference roll rate).
"""


class CriticalSection(Section):
    """Altitudes of the critical-rate curves ω_xkr(H) (paper eqs. (19)-(21))."""

    altitudes_km: ValuesOrRange = option(
        default_factory=lambda: {"min": 200.0, "max": 300.0, "step": 1.0},
        description="Altitudes H: a list, or an evenly spaced grid {min, max, step}.",
        type_text="list or {min, max, step}",
        range_text="inside the atmosphere's range",
        default_text="`{min: 200, max: 300, step: 1}`",
    )
    reference_roll_rate_deg_s: float | None = option(
        None,
        gt=0,
        le=MAX_RATE_DEG_S,
        description="A roll rate ω_x to draw and to intersect with the curves (e.g. 0.4 °/s of the paper's Fig. 4).",
        default_text="none",
    )


class CriticalRatesKind(StudyKind):
    name = "critical_rates"
    description = "critical roll rates (19)-(21) of the resonances (17) versus altitude, for a spacecraft"
    sections = {"critical": CriticalSection}
    common_sections = ("spacecraft", "environment")
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        critical, environment = sections.get("critical"), sections.get("environment")
        if critical is None or environment is None:
            return []
        return grid_altitude_issues("critical.altitudes_km", critical.altitudes_km, environment.atmosphere)

    def size_estimate(self, cases) -> SizeEstimate:
        """Rows of critical_rates.csv: one per (case, altitude, relation)."""
        rows = sum(4.0 * grid_size(case.study.critical.altitudes_km) for case in cases)
        return SizeEstimate(table_rows=rows, drivers={"rows": "critical.altitudes_km"})

    def run(self, cases, context: RunContext) -> KindOutputs:
        from aerostab.analytic.resonance import RESONANCE_RELATIONS
        from aerostab.study.build import box_parameters, circular_flow

        relations = tuple(name for name, _, _ in RESONANCE_RELATIONS)
        many = len(cases) > 1
        columns = {name: [] for name in ("label", "altitude_km", "dynamic_pressure_Pa", "omega_a_deg_s", "relation")}
        columns["omega_xkr_deg_s"] = []
        summary_cases, spacecraft_summary, crossings = [], [], []
        for case in cases:
            study = case.study
            box = box_parameters(study.spacecraft)
            altitudes_km = grid_values(study.critical.altitudes_km)
            flow = circular_flow(study.environment.atmosphere, altitudes_km)
            k_s = box["side_ratio"]
            inertia_ratio_x = box["inertia_x_kg_m2"] / box["transverse_inertia_kg_m2"]
            m_nk = fitted_m_nk(k_s)
            omega_a, critical = critical_curves(box, flow["dynamic_pressure_Pa"], m_nk, inertia_ratio_x)
            omega_a = np.asarray(omega_a)
            rates = {name: np.rad2deg(np.asarray(value)) for name, value in critical.items()}
            spacecraft_summary.append(dict(label=case.label, inertia_ratio_x=inertia_ratio_x, k_s=k_s, m_nk=m_nk))
            for index, altitude in enumerate(altitudes_km):
                for relation in relations:
                    value = float(rates[relation][index])
                    entry = dict(
                        altitude_km=float(altitude),
                        relation=relation,
                        omega_xkr_deg_s=value if math.isfinite(value) else None,
                    )
                    summary_cases.append({"label": case.label, **entry} if many else entry)
                    columns["label"].append(case.label)
                    columns["altitude_km"].append(float(altitude))
                    columns["dynamic_pressure_Pa"].append(float(flow["dynamic_pressure_Pa"][index]))
                    columns["omega_a_deg_s"].append(math.degrees(float(omega_a[index])))
                    columns["relation"].append(relation)
                    columns["omega_xkr_deg_s"].append(value)
            reference = study.critical.reference_roll_rate_deg_s
            if reference is not None:
                for relation in relations:
                    for altitude in crossing_altitudes(altitudes_km, rates[relation], reference):
                        crossings.append(dict(label=case.label, relation=relation, altitude_km=altitude))
        table = {
            name: np.asarray(values, dtype=object if name in ("label", "relation") else float)
            for name, values in columns.items()
        }
        if not many:
            del table["label"]
        tables = {"critical_rates.csv": table}
        if any(case.study.critical.reference_roll_rate_deg_s is not None for case in cases):
            tables["critical_rates_crossings.csv"] = dict(
                label=np.asarray([c["label"] for c in crossings], dtype=object),
                relation=np.asarray([c["relation"] for c in crossings], dtype=object),
                altitude_km=np.asarray([c["altitude_km"] for c in crossings], dtype=float),
                reference_roll_rate_deg_s=np.asarray(
                    [_reference_of(cases, c["label"]) for c in crossings], dtype=float
                ),
            )
        summary = dict(cases=summary_cases, spacecraft=spacecraft_summary, crossings=crossings)
        return KindOutputs(summary=summary, tables=tables, arrays={k: np.asarray(v) for k, v in table.items()})

    def plot(self, results_dir):
        from aerostab.plotting.critical_rates import plot_critical_rates

        return [plot_critical_rates(results_dir)]


def _reference_of(cases, label):
    for case in cases:
        if case.label == label:
            return case.study.critical.reference_roll_rate_deg_s
    return math.nan


def crossing_altitudes(altitudes_km, rates_deg_s, reference_deg_s) -> list[float]:
    """Altitudes where the curve ``rates_deg_s(altitudes_km)`` crosses ``reference_deg_s`` (linear interpolation)."""
    order = np.argsort(altitudes_km)
    h = np.asarray(altitudes_km, dtype=float)[order]
    difference = np.asarray(rates_deg_s, dtype=float)[order] - reference_deg_s
    result = []
    for i in range(len(h) - 1):
        d0, d1 = difference[i], difference[i + 1]
        if not (math.isfinite(d0) and math.isfinite(d1)):
            continue
        if d0 == 0.0:
            result.append(float(h[i]))
        elif d0 * d1 < 0.0:
            result.append(float(h[i] + (h[i + 1] - h[i]) * d0 / (d0 - d1)))
    if len(h) and math.isfinite(difference[-1]) and difference[-1] == 0.0:
        result.append(float(h[-1]))
    return result
