"""Study kind ``design_bound``: the d that keeps α_max below α* with probability p* (docs/models.md#design-synthesis).

With the aerodynamic moment dominant and only the random tip-off rate ``|α̇0|``, the bound
on ``d = Δx·l·b/J_n`` [m/kg] is (:mod:`aerostab.analytic.design`)

- Rayleigh ``|α̇0|`` of scale σ: ``d ≥ π σ² ln(1 − p*) / (4 c0 (cos α* − cos α0) q(H))``  (22)
- uniform ``|α̇0|`` on [0, α̇0max]: ``d ≥ π (α̇0max p*)² / (8 c0 (cos α0 − cos α*) q(H))``  (23)

with ``q(H) = ρ(H) V(H)²/2`` of the circular orbit (atmosphere at rest). The kind evaluates
the required d for every combination of altitude, α* and rate of the ``design`` section
and, in the other direction, the largest σ (or α̇0max) that the study's spacecraft — its
own d and c0 — tolerates there: how a tolerance on the deployer, or on the residual rate
after detumbling, is set. ``design.report_altitude_km`` adds that tolerance at one altitude
(e.g. SamSat-QB50 at 380 km). The nomogram figure (paper Figs. 6, 7) puts d(H) for several
σ beside d = Δx l b/J_n of the spacecraft's box for several J_n.
"""

import functools
import math
from typing import Annotated, Literal, NamedTuple, Union

import numpy as np
from pydantic import Field

from aerostab.spacecraft_values import MAX_INERTIA_KG_M2
from aerostab.study.cross_checks import altitude_issues, grid_altitude_issues
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import (
    MAX_RATE_DEG_S,
    GridRange,
    Section,
    ValuesOrRange,
    grid_size,
    grid_values,
    option,
)


@functools.cache
def _bounds():
    """Bounds (22), (23) and their inverses per rate law, compiled once: ``(required, allowed)``.

    JAX is imported when a study runs, not when one is validated.
    """
    import jax

    from aerostab.analytic import design

    required = {
        "rayleigh": jax.jit(design.required_design_parameter_rayleigh),
        "uniform": jax.jit(design.required_design_parameter_uniform),
    }
    allowed = {"rayleigh": jax.jit(design.allowed_sigma_rayleigh), "uniform": jax.jit(design.allowed_rate_max_uniform)}
    return required, allowed


#: rate law → (its key in the design.rates section, the summary key of the tolerated rate, symbol).
_LAW_KEYS = {
    "rayleigh": ("sigma_deg_s", "sigma_allowed_deg_s", "σ"),
    "uniform": ("max_deg_s", "max_allowed_deg_s", "α̇0max"),
}

OUTPUTS_DOC = """\
- `design_bound.csv`: one row per combination (altitude × α* × rate, for every case):
  `label, case, altitude_km, alpha_star_deg, p_star, alpha0_deg, law, rate_deg_s` (σ for the
  Rayleigh law, α̇0max for the uniform one), `dynamic_pressure_Pa, d_required_m_per_kg,
  d_spacecraft_m_per_kg, meets_requirement, allowed_rate_deg_s` (the largest σ, or α̇0max,
  that the spacecraft tolerates at that altitude and α*).
- `design_nomogram.csv`: `case, cp_offset_m, transverse_inertia_kg_m2, d_m_per_kg` — d = Δx l b/J_n
  of the case's box (its l, b) over `design.nomogram` (the right-hand panel).
- `design_tolerated.csv` (with `report_altitude_km`): `case, altitude_km, alpha_star_deg, p_star,
  law, allowed_rate_deg_s` — the largest σ (or α̇0max) the spacecraft tolerates there.
- `design_nomogram.png`: one panel per α*: required d against H for each rate (log scale),
  the spacecraft's d as a horizontal line; beside them, d against Δx for several J_n with the
  spacecraft marked (paper Figs. 6, 7).
- `summary.json`: `cases`: a list of `{label, altitude_km, alpha_star_deg, p_star,
  d_required_m_per_kg, sigma_allowed_deg_s}` (plus `case`, `law`, `sigma_deg_s` or `max_deg_s`,
  `d_spacecraft_m_per_kg`, `meets_requirement`; with the uniform law `sigma_allowed_deg_s` is
  null and `max_allowed_deg_s` holds the tolerated bound); `spacecraft`: per case `{case,
  d_m_per_kg, cp_offset_m, transverse_inertia_kg_m2, drag_coefficient}`; `tolerated` (with
  `report_altitude_km`): a list of `{case, altitude_km, alpha_star_deg, p_star, law,
  sigma_allowed_deg_s | max_allowed_deg_s}`.
"""


class RayleighDesignRates(Section):
    """Rayleigh-distributed |α̇0| (scale σ): bound (22)."""

    law: Literal["rayleigh"] = option(description="Rayleigh |α̇0|, bound (22).")
    sigma_deg_s: list[float] = option(description="Rayleigh scales σ of |α̇0|, one curve each.", range_text="each > 0")


class UniformDesignRates(Section):
    """|α̇0| uniform on [0, α̇0max]: bound (23)."""

    law: Literal["uniform"] = option(description="Uniform |α̇0|, bound (23).")
    max_deg_s: list[float] = option(description="Upper bounds α̇0max of |α̇0|, one curve each.", range_text="each > 0")


DesignRates = Annotated[Union[RayleighDesignRates, UniformDesignRates], Field(discriminator="law")]  # noqa: UP007


class NomogramSection(Section):
    """The right-hand panel of the nomogram: d = Δx l b/J_n of the spacecraft's box against Δx, for several J_n."""

    cp_offset_m: GridRange = option(
        default_factory=lambda: GridRange(min=0.0, max=0.1, step=0.001),
        description="Static stability margins Δx of the panel: {min, max, step}.",
        type_text="{min, max, step}",
        default_text="`{min: 0, max: 0.1, step: 0.001}`",
    )
    transverse_inertia_kg_m2: list[float] = option(
        default_factory=lambda: [0.01, 0.015, 0.02, 0.025, 0.03],
        description="Transverse inertias J_n, one line each.",
        range_text="each > 0",
    )


class DesignSection(Section):
    """Requirement α_max < α* with probability p*, and the tip-off law of |α̇0| (eqs. (22), (23))."""

    altitude_km: ValuesOrRange = option(
        default_factory=lambda: GridRange(min=250.0, max=500.0, step=10.0),
        description="Altitudes H: a list, or an evenly spaced grid {min, max, step}.",
        type_text="list or {min, max, step}",
        range_text="inside the atmosphere's range",
        default_text="`{min: 250, max: 500, step: 10}`",
    )
    alpha_star_deg: list[float] = option(
        default_factory=lambda: [20.0, 30.0],
        description="Largest acceptable angle of attack α*, one nomogram panel each.",
        range_text="each in (alpha0_deg, 180]",
    )
    p_star: float = option(0.95, gt=0, lt=1, description="Required probability p* of α_max < α*.")
    alpha0_deg: float = option(0.0, ge=0, lt=180, description="Initial angle of attack α0.")
    rates: DesignRates = option(
        default_factory=lambda: RayleighDesignRates(law="rayleigh", sigma_deg_s=[0.05, 0.1, 0.15, 0.2, 0.3]),
        description="Law of |α̇0|: {law: rayleigh, sigma_deg_s: [...]} (22) or {law: uniform, max_deg_s: [...]} (23).",
        type_text="mapping",
        default_text="`{law: rayleigh, sigma_deg_s: [0.05, 0.1, 0.15, 0.2, 0.3]}`",
    )
    report_altitude_km: float | None = option(
        None,
        ge=100,
        le=1200,
        description="Also report the largest rate the spacecraft tolerates at this altitude (for each α*).",
        default_text="none",
    )
    nomogram: NomogramSection = option(default_factory=NomogramSection, description="Right-hand panel: d against Δx.")


def _positive_list_issues(path: str, values, high: float) -> list[tuple[str, str]]:
    issues = [] if values else [(path, "must list at least one value, got []")]
    for index, value in enumerate(values):
        if not 0 < value <= high:
            issues.append((f"{path}[{index}]", f"must be greater than 0 and at most {high:g}, got {value:g}"))
    return issues


class DesignBoundKind(StudyKind):
    name = "design_bound"
    description = "required design parameter d = Δx l b/J_n (22), (23) versus H; the tip-off rate a design tolerates"
    sections = {"design": DesignSection}
    common_sections = ("spacecraft", "environment")
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        section, environment = sections.get("design"), sections.get("environment")
        if section is None:
            return []
        issues = []
        if environment is not None:
            issues += grid_altitude_issues("design.altitude_km", section.altitude_km, environment.atmosphere)
            if section.report_altitude_km is not None:
                issues += altitude_issues(
                    "design.report_altitude_km", [section.report_altitude_km], environment.atmosphere, indexed=False
                )
        if not section.alpha_star_deg:
            issues.append(("design.alpha_star_deg", "must list at least one value, got []"))
        for index, alpha_star in enumerate(section.alpha_star_deg):
            if not section.alpha0_deg < alpha_star <= 180.0:
                issues.append(
                    (
                        f"design.alpha_star_deg[{index}]",
                        f"must be greater than alpha0_deg = {section.alpha0_deg:g} and at most 180, got {alpha_star:g}",
                    )
                )
        rate_key = _LAW_KEYS[section.rates.law][0]
        issues += _positive_list_issues(f"design.rates.{rate_key}", getattr(section.rates, rate_key), MAX_RATE_DEG_S)
        issues += _positive_list_issues(
            "design.nomogram.transverse_inertia_kg_m2", section.nomogram.transverse_inertia_kg_m2, MAX_INERTIA_KG_M2
        )
        return issues

    def size_estimate(self, cases) -> SizeEstimate:
        """Rows of design_bound.csv (case × altitude × α* × rate) and of the nomogram (Δx × J_n)."""
        rows = 0.0
        for case in cases:
            section = case.study.design
            rates = getattr(section.rates, _LAW_KEYS[section.rates.law][0])
            rows += float(grid_size(section.altitude_km)) * len(section.alpha_star_deg) * len(rates)
            rows += float(grid_size(section.nomogram.cp_offset_m)) * len(section.nomogram.transverse_inertia_kg_m2)
        return SizeEstimate(table_rows=rows, drivers={"rows": "design.altitude_km"})

    def run(self, cases, context: RunContext) -> KindOutputs:
        rows, nomogram, spacecraft_rows, tolerated = [], [], [], []
        for case in cases:
            bounds = _evaluate(case.study)
            rows += _bound_rows(case.label, case.study.design, bounds, many=len(cases) > 1)
            spacecraft_rows.append(_spacecraft_entry(case.label, bounds.box))
            nomogram += _nomogram_points(case.label, case.study.design.nomogram, bounds.box)
            tolerated += _tolerated_entries(case.label, case.study, bounds)
        table, nomogram_table = _bound_table(rows), _nomogram_table(nomogram)
        tables = {"design_bound.csv": table, "design_nomogram.csv": nomogram_table}
        if tolerated:
            tables["design_tolerated.csv"] = _tolerated_table(tolerated)
        summary = dict(cases=[_summary_entry(row) for row in rows], spacecraft=spacecraft_rows, tolerated=tolerated)
        return KindOutputs(
            summary=summary,
            tables=tables,
            arrays={**table, **{f"nomogram_{key}": value for key, value in nomogram_table.items()}},
        )

    def plot(self, results_dir):
        from aerostab.plotting.design_bound import plot_design_nomogram

        return [plot_design_nomogram(results_dir)]


class _Bounds(NamedTuple):
    """One case evaluated: the spacecraft's box, the grid, and bounds (22)/(23) and their inverses on it."""

    box: dict
    law: str
    rates_deg_s: np.ndarray
    altitudes_km: np.ndarray
    alpha_star_deg: np.ndarray
    pressure_Pa: np.ndarray
    required: np.ndarray  # [altitude, α*, rate]
    allowed_deg_s: np.ndarray  # [altitude, α*]


def _evaluate(study) -> _Bounds:
    """The required d on the case's grid of altitude × α* × rate, and the rate its spacecraft tolerates."""
    from aerostab.study.build import box_parameters, circular_flow

    required_bound, allowed_bound = _bounds()
    section = study.design
    box = box_parameters(study.spacecraft)
    law = section.rates.law
    rates_deg_s = np.asarray(getattr(section.rates, _LAW_KEYS[law][0]), dtype=float)
    altitudes_km = grid_values(section.altitude_km)
    alpha_star = np.asarray(section.alpha_star_deg, dtype=float)
    pressure = circular_flow(study.environment.atmosphere, altitudes_km)["dynamic_pressure_Pa"]
    c0, d_spacecraft = box["drag_coefficient"], box["design_parameter_m_per_kg"]
    p_star, alpha0 = section.p_star, math.radians(section.alpha0_deg)
    required = np.asarray(
        required_bound[law](
            np.deg2rad(rates_deg_s)[None, None, :],
            p_star,
            np.deg2rad(alpha_star)[None, :, None],
            alpha0,
            c0,
            pressure[:, None, None],
        )
    )
    allowed = allowed_bound[law](d_spacecraft, p_star, np.deg2rad(alpha_star)[None, :], alpha0, c0, pressure[:, None])
    return _Bounds(box, law, rates_deg_s, altitudes_km, alpha_star, pressure, required, np.rad2deg(np.asarray(allowed)))


def _bound_rows(label: str, section, bounds: _Bounds, many: bool) -> list[dict]:
    """The rows of design_bound.csv of one case: one per altitude × α* × rate."""
    d_spacecraft = bounds.box["design_parameter_m_per_kg"]
    symbol = _LAW_KEYS[bounds.law][2]
    rows = []
    for i, altitude in enumerate(bounds.altitudes_km):
        for j, a_star in enumerate(bounds.alpha_star_deg):
            for k, rate in enumerate(bounds.rates_deg_s):
                name = f"{altitude:g} km, α* = {a_star:g}°, {symbol} = {rate:g}°/s"
                rows.append(
                    dict(
                        label=f"{label}, {name}" if many else name,
                        case=label,
                        altitude_km=float(altitude),
                        alpha_star_deg=float(a_star),
                        p_star=section.p_star,
                        alpha0_deg=section.alpha0_deg,
                        law=bounds.law,
                        rate_deg_s=float(rate),
                        dynamic_pressure_Pa=float(bounds.pressure_Pa[i]),
                        d_required_m_per_kg=float(bounds.required[i, j, k]),
                        d_spacecraft_m_per_kg=d_spacecraft,
                        meets_requirement=bool(d_spacecraft >= bounds.required[i, j, k]),
                        allowed_rate_deg_s=float(bounds.allowed_deg_s[i, j]),
                    )
                )
    return rows


def _spacecraft_entry(label: str, box: dict) -> dict:
    return dict(
        case=label,
        d_m_per_kg=box["design_parameter_m_per_kg"],
        cp_offset_m=box["cp_offset_m"],
        transverse_inertia_kg_m2=box["transverse_inertia_kg_m2"],
        drag_coefficient=box["drag_coefficient"],
    )


def _nomogram_points(label: str, nomogram, box: dict) -> list[tuple]:
    """``(case, Δx, J_n, d)`` of the right-hand panel: d = Δx l b/J_n of the case's box."""
    from aerostab.analytic import design

    cp_offsets = grid_values(nomogram.cp_offset_m)
    points = []
    for inertia in nomogram.transverse_inertia_kg_m2:
        d_values = np.asarray(design.design_parameter(cp_offsets, box["length_m"], box["width_m"], inertia))
        for cp_offset, d_value in zip(cp_offsets, d_values, strict=True):
            points.append((label, float(cp_offset), float(inertia), float(d_value)))
    return points


def _tolerated_entries(label: str, study, bounds: _Bounds) -> list[dict]:
    """The largest rate the spacecraft tolerates at ``design.report_altitude_km``, per α* (none without it)."""
    from aerostab.study.build import circular_flow

    section = study.design
    if section.report_altitude_km is None:
        return []
    _, allowed_bound = _bounds()
    box, allowed_key = bounds.box, _LAW_KEYS[bounds.law][1]
    pressure = circular_flow(study.environment.atmosphere, [section.report_altitude_km])["dynamic_pressure_Pa"][0]
    report = np.rad2deg(
        np.asarray(
            allowed_bound[bounds.law](
                box["design_parameter_m_per_kg"],
                section.p_star,
                np.deg2rad(bounds.alpha_star_deg),
                math.radians(section.alpha0_deg),
                box["drag_coefficient"],
                pressure,
            )
        )
    )
    return [
        {
            "case": label,
            "altitude_km": section.report_altitude_km,
            "alpha_star_deg": float(a_star),
            "p_star": section.p_star,
            "law": bounds.law,
            allowed_key: float(value),
        }
        for a_star, value in zip(bounds.alpha_star_deg, np.atleast_1d(report), strict=True)
    ]


def _summary_entry(row: dict) -> dict:
    """A row of design_bound.csv as a summary entry (the tolerated rate under its law's key)."""
    rate_key = _LAW_KEYS[row["law"]][0]
    entry = {key: row[key] for key in ("label", "altitude_km", "alpha_star_deg", "p_star", "d_required_m_per_kg")}
    entry["sigma_allowed_deg_s"] = row["allowed_rate_deg_s"] if row["law"] == "rayleigh" else None
    if row["law"] == "uniform":
        entry["max_allowed_deg_s"] = row["allowed_rate_deg_s"]
    entry.update(
        case=row["case"],
        law=row["law"],
        **{rate_key: row["rate_deg_s"]},
        d_spacecraft_m_per_kg=row["d_spacecraft_m_per_kg"],
        meets_requirement=row["meets_requirement"],
    )
    return entry


def _bound_table(rows: list[dict]) -> dict[str, np.ndarray]:
    table = {key: np.asarray([row[key] for row in rows]) for key in rows[0]}
    for key in ("label", "case", "law"):
        table[key] = np.asarray(table[key], dtype=object)
    return table


def _nomogram_table(points: list[tuple]) -> dict[str, np.ndarray]:
    return dict(
        case=np.asarray([point[0] for point in points], dtype=object),
        cp_offset_m=np.asarray([point[1] for point in points]),
        transverse_inertia_kg_m2=np.asarray([point[2] for point in points]),
        d_m_per_kg=np.asarray([point[3] for point in points]),
    )


def _tolerated_table(tolerated: list[dict]) -> dict[str, np.ndarray]:
    return dict(
        case=np.asarray([row["case"] for row in tolerated], dtype=object),
        altitude_km=np.asarray([row["altitude_km"] for row in tolerated], dtype=float),
        alpha_star_deg=np.asarray([row["alpha_star_deg"] for row in tolerated], dtype=float),
        p_star=np.asarray([row["p_star"] for row in tolerated], dtype=float),
        law=np.asarray([row["law"] for row in tolerated], dtype=object),
        allowed_rate_deg_s=np.asarray(
            [row.get("sigma_allowed_deg_s", row.get("max_allowed_deg_s")) for row in tolerated], dtype=float
        ),
    )
