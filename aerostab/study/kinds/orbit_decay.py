"""Study kind ``orbit_decay``: altitude against time and lifetime of several satellites (paper Fig. 1).

Each satellite is a ballistic coefficient ``σ_x = c0 A / m`` [m²/kg] — its mass, drag
coefficient and *mean* projected area normal to the flow, given directly or from a box
spacecraft (a preset) and an attitude assumption:

- ``stabilised``: flying nose-first, ``A = S = b_y b_z`` (the aerodynamically stabilised 3U);
- ``tumbling``: ``A`` = surface / 4, the projected area of a convex body averaged over all
  orientations (Cauchy), ``(l b_y + l b_z + b_y b_z)/2`` for the box.

The circular orbit decays as ``dh/dt = −σ_x ρ(h) sqrt(μ (R_E + h))``
(:func:`aerostab.analytic.scaling.integrate_decay`, RK4 in altitude with a fixed step) from
``decay.altitude0_km`` over ``decay.duration_days``; the lifetime — the time to fall to
``decay.end_altitude_km`` — is the same equation integrated exactly in altitude
(:func:`aerostab.analytic.scaling.lifetime`, quadrature), so it needs no time horizon. The
decay rates of the satellites are compared with that of ``decay.reference``: the ratio of
their mean rates over the duration (altitude lost per day; until re-entry if earlier), and
of their initial rates (the ratio of the ballistic coefficients).
"""

import functools
import math
from typing import Literal

import numpy as np

from aerostab.constants import DEFAULT_DRAG_COEFFICIENT
from aerostab.study.cross_checks import altitude_issues, resolved_spacecraft_section, spacecraft_issues
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.kinds.values import nan_if_none
from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import (
    Section,
    SpacecraftSection,
    option,
)


@functools.cache
def _compiled():
    """``(integrate_decay, lifetime, decay_rate)`` compiled once (JAX is imported when a study runs, not when it
    is validated)."""
    import equinox as eqx

    from aerostab.analytic import scaling

    return eqx.filter_jit(scaling.integrate_decay), eqx.filter_jit(scaling.lifetime), eqx.filter_jit(scaling.decay_rate)


DAY_S = 86400.0
#: Mean Gregorian month [days] (the figure's time axis).
MONTH_DAYS = 365.2425 / 12.0

OUTPUTS_DOC = """\
- `orbit_decay.csv`: `label, t_days, t_months, altitude_km` — the altitude history of each
  satellite on the step grid; for one that falls to `end_altitude_km` within the duration the
  history ends there, at its lifetime.
- `orbit_decay_satellites.csv`: one row per satellite: `label, mass_kg, area_m2, area_from,
  drag_coefficient, ballistic_coefficient_m2_kg, lifetime_days, altitude_after_km,
  initial_decay_rate_km_day, mean_decay_rate_km_day`.
- `orbit_decay.png`: altitude [km] against time [months], one line per satellite, with σ_x
  and the altitude lost in the legend.
- `summary.json`: `satellites`: a list of `{label, ballistic_coefficient_m2_kg, lifetime_days,
  altitude_after_days, mass_kg, area_m2, area_from, drag_coefficient, initial_decay_rate_km_day,
  mean_decay_rate_km_day}` (`altitude_after_days`: the altitude in km after `duration_days`,
  null if the satellite fell below `end_altitude_km` before; `lifetime_days`: the time to fall
  from `altitude0_km` to `end_altitude_km`, null only if not finite); `decay_rate_ratio`: an
  object keyed `"<label> / <reference>"` → ratio of the mean decay rates over the duration;
  `initial_decay_rate_ratio`: likewise for the rates at `altitude0_km`; `decay_rate_reference`;
  `altitude0_km`, `duration_days`, `end_altitude_km`.
"""


class SatelliteSection(Section):
    """One satellite: a label, and either mass + mean area, or a box spacecraft + attitude assumption."""

    label: str = option(description="Name in the tables, legend and summary (unique).")
    mass_kg: float | None = option(
        None,
        ge=0.01,
        le=1e5,
        description="Mass (required without `spacecraft`; overrides the spacecraft's).",
        default_text="none",
    )
    area_m2: float | None = option(
        None,
        ge=1e-4,
        le=1e4,
        description="Mean projected area normal to the flow (instead of `spacecraft` + `attitude`).",
        default_text="none",
    )
    spacecraft: SpacecraftSection | None = option(
        None,
        description="A box spacecraft (keys as in the `spacecraft` section, e.g. {preset: samsat-218d}).",
        type_text="mapping",
        default_text="none",
    )
    attitude: Literal["stabilised", "tumbling"] | None = option(
        None,
        description="With `spacecraft`: `stabilised` (A = b_y b_z, nose-first) or `tumbling` (A = surface/4).",
        default_text="none",
    )
    drag_coefficient: float | None = option(
        None, ge=0.5, le=5, description="c0 (default: the spacecraft's, else 2.2).", default_text="spacecraft's or 2.2"
    )
    source: str = option("", description="Where the mass and area come from (copied into the results).")


class DecaySection(Section):
    """Circular-orbit decay by drag: start altitude, duration, lifetime threshold, satellites."""

    altitude0_km: float = option(ge=100, le=1200, description="Initial altitude of the circular orbit.")
    duration_days: float = option(gt=0, le=36_525, description="Time span of the altitude histories.")
    end_altitude_km: float = option(
        150.0, ge=80, le=1200, description="The lifetime is the time to fall to this altitude."
    )
    step_days: float = option(0.25, ge=1e-4, le=30, description="Step of the RK4 integration and of the tables.")
    satellites: list[SatelliteSection] = option(
        description="The satellites to compare.", type_text="list of mappings (below)"
    )
    reference: str | None = option(
        None,
        description="Label of the satellite whose decay rate divides the others' (default: the last one).",
        default_text="the last satellite",
    )


def satellite_parameters(satellite: SatelliteSection) -> dict:
    """Mass, area (and where it comes from), c0 and σ_x of one (validated) satellite entry."""
    from aerostab.analytic import scaling
    from aerostab.study.build import box_parameters

    if satellite.spacecraft is not None:
        box = box_parameters(resolved_spacecraft_section(satellite.spacecraft))
        if satellite.attitude == "stabilised":
            area, area_from = box["reference_area_m2"], "stabilised: S = b_y b_z"
        else:
            area, area_from = float(scaling.mean_projected_area(box["size_m"])), "tumbling: surface / 4"
        mass = satellite.mass_kg if satellite.mass_kg is not None else box["mass_kg"]
        drag = satellite.drag_coefficient if satellite.drag_coefficient is not None else box["drag_coefficient"]
    else:
        area, area_from, mass = satellite.area_m2, "given", satellite.mass_kg
        drag = satellite.drag_coefficient if satellite.drag_coefficient is not None else DEFAULT_DRAG_COEFFICIENT
    return dict(
        mass_kg=float(mass),
        area_m2=float(area),
        area_from=area_from,
        drag_coefficient=float(drag),
        ballistic_coefficient_m2_kg=float(scaling.ballistic_coefficient(drag, area, mass)),
    )


class OrbitDecayKind(StudyKind):
    name = "orbit_decay"
    description = "altitude against time and lifetime of decaying circular orbits for several satellites"
    sections = {"decay": DecaySection}
    common_sections = ("environment",)
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        section, environment = sections.get("decay"), sections.get("environment")
        if section is None:
            return []
        issues = []
        if environment is not None:
            for key in ("altitude0_km", "end_altitude_km"):
                issues += altitude_issues(
                    f"decay.{key}", [getattr(section, key)], environment.atmosphere, indexed=False
                )
        if section.end_altitude_km >= section.altitude0_km:
            issues.append(
                (
                    "decay.end_altitude_km",
                    f"must be below altitude0_km = {section.altitude0_km:g}, got {section.end_altitude_km:g}",
                )
            )
        if not section.satellites:
            issues.append(("decay.satellites", "must list at least one satellite, got []"))
        labels = {}
        for index, satellite in enumerate(section.satellites):
            where = f"decay.satellites[{index}]"
            if satellite.label in labels:
                issues.append(
                    (
                        f"{where}.label",
                        f"repeats the label of satellites[{labels[satellite.label]}], got {satellite.label!r}",
                    )
                )
            labels.setdefault(satellite.label, index)
            if satellite.spacecraft is not None:
                if satellite.area_m2 is not None:
                    issues.append((f"{where}.area_m2", "give either area_m2 or spacecraft + attitude, not both"))
                if satellite.attitude is None:
                    issues.append((f"{where}.attitude", "required with spacecraft: 'stabilised' or 'tumbling'"))
                issues += spacecraft_issues(satellite.spacecraft, f"{where}.spacecraft")
            else:
                if satellite.area_m2 is None:
                    issues.append((f"{where}.area_m2", "required without spacecraft (the mean projected area)"))
                if satellite.mass_kg is None:
                    issues.append((f"{where}.mass_kg", "required without spacecraft"))
                if satellite.attitude is not None:
                    issues.append((f"{where}.attitude", "only with spacecraft (area_m2 is already the mean area)"))
        if section.reference is not None and section.reference not in labels:
            issues.append(
                (
                    "decay.reference",
                    f"must be one of the satellite labels ({', '.join(map(repr, labels))}), got {section.reference!r}",
                )
            )
        return issues

    def check_study(self, cases):
        return self.single_case_issues(cases, "list the satellites in decay.satellites instead")

    def size_estimate(self, cases) -> SizeEstimate:
        """RK4 steps and rows of the altitude histories: one per step and satellite."""
        section = cases[0].study.decay
        rows = section.duration_days / section.step_days * len(section.satellites)
        return SizeEstimate(
            lane_steps=rows, table_rows=rows, drivers={"work": "decay.step_days", "rows": "decay.step_days"}
        )

    def run(self, cases, context: RunContext) -> KindOutputs:
        from aerostab.study.build import build_atmosphere

        study = cases[0].study
        section = study.decay
        atmosphere = build_atmosphere(study.environment.atmosphere)
        rows, history = [], {"label": [], "t_days": [], "t_months": [], "altitude_km": []}
        for satellite in section.satellites:
            row, t_days, altitude_km = _decay(satellite, section, atmosphere)
            rows.append(row)
            history["label"].append(np.full(len(t_days), satellite.label, dtype=object))
            history["t_days"].append(t_days)
            history["t_months"].append(t_days / MONTH_DAYS)
            history["altitude_km"].append(altitude_km)
        reference = section.reference or section.satellites[-1].label
        summary = dict(
            satellites=rows,
            decay_rate_ratio=_rate_ratios(rows, reference, "mean_decay_rate_km_day"),
            initial_decay_rate_ratio=_rate_ratios(rows, reference, "initial_decay_rate_km_day"),
            decay_rate_reference=reference,
            altitude0_km=section.altitude0_km,
            duration_days=section.duration_days,
            end_altitude_km=section.end_altitude_km,
        )
        history_table = {key: np.concatenate(parts) for key, parts in history.items()}
        satellites_table = _satellites_table(rows)
        return KindOutputs(
            summary=summary,
            tables={"orbit_decay.csv": history_table, "orbit_decay_satellites.csv": satellites_table},
            arrays={**history_table, **{f"satellite_{k}": v for k, v in satellites_table.items()}},
        )

    def plot(self, results_dir):
        from aerostab.plotting.orbit_decay import plot_orbit_decay

        return [plot_orbit_decay(results_dir)]


def _decay(satellite, section, atmosphere) -> tuple[dict, np.ndarray, np.ndarray]:
    """``(summary row, t_days, altitude_km)`` of one satellite: its history, lifetime and decay rates."""
    import jax.numpy as jnp

    integrate_decay, lifetime, decay_rate = _compiled()
    altitude0_m, end_m = section.altitude0_km * 1e3, section.end_altitude_km * 1e3
    duration_s, step_s = section.duration_days * DAY_S, section.step_days * DAY_S
    parameters = satellite_parameters(satellite)
    sigma = jnp.asarray(parameters["ballistic_coefficient_m2_kg"])
    t_s, altitude_m = integrate_decay(
        jnp.asarray(altitude0_m), sigma, atmosphere, float(duration_s), float(step_s), min_altitude_m=end_m
    )
    t_days, altitude_km = np.asarray(t_s) / DAY_S, np.asarray(altitude_m) / 1e3
    keep = t_days <= section.duration_days * (1 + 1e-12)
    t_days, altitude_km = t_days[keep], altitude_km[keep]
    lifetime_days = float(lifetime(jnp.asarray(altitude0_m), sigma, atmosphere, jnp.asarray(end_m))) / DAY_S
    fell = not np.isfinite(altitude_km[-1])
    if fell and math.isfinite(lifetime_days):  # end the history on the exact re-entry point
        inside = np.isfinite(altitude_km) & (t_days < lifetime_days)
        t_days = np.concatenate([t_days[inside], [lifetime_days]])
        altitude_km = np.concatenate([altitude_km[inside], [section.end_altitude_km]])
    if fell and math.isfinite(lifetime_days):
        mean_rate = (section.altitude0_km - section.end_altitude_km) / lifetime_days
    else:
        mean_rate = (section.altitude0_km - float(altitude_km[-1])) / float(t_days[-1])
    row = dict(
        label=satellite.label,
        **parameters,
        lifetime_days=lifetime_days if math.isfinite(lifetime_days) else None,
        altitude_after_days=None if fell else float(altitude_km[-1]),
        initial_decay_rate_km_day=-float(decay_rate(jnp.asarray(altitude0_m), sigma, atmosphere)) * DAY_S / 1e3,
        mean_decay_rate_km_day=mean_rate,
        source=satellite.source,
    )
    return row, t_days, altitude_km


def _rate_ratios(rows: list[dict], reference: str, key: str) -> dict[str, float]:
    """``{"<label> / <reference>": rate / reference's rate}`` for the rate ``key`` of every other satellite."""
    reference_rate = next(row for row in rows if row["label"] == reference)[key]
    return {f"{row['label']} / {reference}": row[key] / reference_rate for row in rows if row["label"] != reference}


#: Columns of orbit_decay_satellites.csv after the label (`altitude_after_km`: the summary's `altitude_after_days`).
_SATELLITE_COLUMNS = (
    "mass_kg",
    "area_m2",
    "area_from",
    "drag_coefficient",
    "ballistic_coefficient_m2_kg",
    "lifetime_days",
    "altitude_after_km",
    "initial_decay_rate_km_day",
    "mean_decay_rate_km_day",
)


def _satellites_table(rows: list[dict]) -> dict[str, np.ndarray]:
    """orbit_decay_satellites.csv: one row per satellite, numbers as floats (NaN for null)."""
    table = {"label": np.asarray([row["label"] for row in rows], dtype=object)}
    for column in _SATELLITE_COLUMNS:
        values = [row["altitude_after_days" if column == "altitude_after_km" else column] for row in rows]
        if column == "area_from":
            table[column] = np.asarray(values, dtype=object)
        else:
            table[column] = np.asarray([nan_if_none(value) for value in values], dtype=float)
    return table
