"""Study kind ``torque_ratio``: largest aerodynamic over largest gravity-gradient moment (paper Fig. 2;
``docs/models.md#analytic-laws``).

``ratio = max M_a / max M_g``, both maxima over the attitude
(:func:`aerostab.analytic.scaling.max_aero_to_max_gravity_ratio`): the aerodynamic moment of
the box (1) at its worst angle of attack and spin angle, ``Δx c0 q (L + sqrt(S² + L²))/2``
with ``L = l sqrt(b_y² + b_z²)``, over ``3 |J_n − J_x| ω_orb²/2``; ``q = ρ V²/2`` and
``ω_orb`` of the circular orbit (atmosphere at rest, as in the paper's analysis).

Two parts, either or both:

- ``map`` (the paper's Fig. 2): the plane of altitude H and relative margin Δx̄ = Δx/l for a
  3U (``map.spacecraft``) and for satellites ``scale`` times larger in every dimension with
  the same density (mass ×N³, inertia ×N⁵, Δx ×N at equal Δx̄). The ratio is linear in Δx̄,
  so the boundary ratio = 1 is a curve ``Δx̄(H)`` above which the aerodynamic moment dominates.
- ``cases`` (or one top-level ``spacecraft`` + ``orbit``): the ratio of each spacecraft at its
  own altitude (the presets: SamSat-218D at 486 km, SamSat-QB50 at 405 km).
"""

import functools

import numpy as np

from aerostab.study.cross_checks import grid_altitude_issues, resolved_spacecraft_section, spacecraft_issues
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import (
    RangeTriple,
    Section,
    SpacecraftSection,
    grid_size,
    grid_values,
    option,
)


@functools.cache
def _closed_forms():
    """``(ratio, boundary, scale)``: the closed forms, compiled once per shape (evaluated eagerly, every jnp
    operation would compile). JAX is imported when a study runs, not when one is validated."""
    import jax

    from aerostab.analytic import scaling

    return (
        jax.jit(scaling.max_aero_to_max_gravity_ratio),
        jax.jit(scaling.margin_boundary),
        jax.jit(scaling.scale_spacecraft_parameters),
    )


def _ratio(*args):
    return _closed_forms()[0](*args)


def _boundary(*args):
    return _closed_forms()[1](*args)


def _scale(*args):
    return _closed_forms()[2](*args)


#: What the boundary depends on.
_BOUNDARY_KEYS = ("size_m", "inertia_x_kg_m2", "transverse_inertia_kg_m2", "drag_coefficient")

OUTPUTS_DOC = """\
- `torque_ratio_cases.csv`: one row per case: `label, altitude_km, relative_margin,
  ratio_max_aero_to_max_gravity, relative_margin_boundary` (the Δx̄ at which this
  spacecraft's ratio would be 1 at its altitude), `aero_dominates`.
- `torque_ratio_boundary.csv` (with `map`): `curve, scale, altitude_km, relative_margin_boundary`
  — the boundary ratio = 1 for each map scale (`curve` = `scale 1`, `scale 10`, …) and, over
  the same altitudes, for each case's own spacecraft (`curve` = the case label, `scale` 1)
  where its size, inertia or c0 differ from the map's base satellite.
- `torque_ratio_map.npz` (with `map`): `altitude_km` (n_H), `relative_margin` (n_Δx̄),
  `scale` (n_scale) and `ratio` [n_scale, n_H, n_Δx̄].
- `torque_ratio.png`: the (H, Δx̄) plane, Δx̄ on a log scale, the boundary of each scale
  with the region where the aerodynamic moment dominates shaded, the cases marked at their
  altitude and margin with their ratio.
- `summary.json`: `cases`: a list of `{label, altitude_km, ratio_max_aero_to_max_gravity,
  relative_margin, relative_margin_boundary, aero_dominates}`; with a map, `map`:
  `{spacecraft, scales, density_ratio, boundary_at_altitudes_km: {altitude_km: [..],
  scale N: [..]}}` (the boundary every 50 km of the map's altitudes).
"""


class MapSection(Section):
    """The (altitude, relative margin) plane of the ratio, for a 3U and larger similar satellites (paper Fig. 2)."""

    spacecraft: SpacecraftSection = option(
        default_factory=lambda: SpacecraftSection(preset="samsat-qb50"),
        description="The base satellite of the map (keys as in the `spacecraft` section); its Δx is "
        "replaced by Δx̄·l over the map.",
        type_text="mapping",
        default_text="`{preset: samsat-qb50}`",
    )
    altitude_km: RangeTriple = option(
        default_factory=lambda: [200.0, 800.0, 10.0],
        description="Altitudes H of the map: [min, max, step].",
        type_text="[min, max, step]",
        range_text="inside the atmosphere's range",
        default_text="`[200, 800, 10]`",
    )
    relative_margin: RangeTriple = option(
        default_factory=lambda: [0.005, 0.5, 0.005],
        description="Relative static stability margins Δx̄ = Δx/l of the map: [min, max, step].",
        type_text="[min, max, step]",
        range_text="0 < min, max <= 0.5",
        default_text="`[0.005, 0.5, 0.005]`",
    )
    scale: list[float] = option(
        default_factory=lambda: [1.0, 10.0],
        description="Size factors N of the similar satellites (1: the base satellite itself).",
        range_text="each > 0",
    )
    density_ratio: float = option(
        1.0, gt=0, le=100, description="Volumetric density of the scaled satellites over the base one's (γ)."
    )


class TorqueRatioKind(StudyKind):
    name = "torque_ratio"
    description = "largest aerodynamic over largest gravity-gradient moment: (H, Δx̄) map and per-case ratios"
    sections = {"map": MapSection}
    common_sections = ("spacecraft", "orbit", "environment")
    optional_sections = ("spacecraft", "orbit", "map")
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        issues = []
        spacecraft, orbit, section, environment = (
            sections.get(k) for k in ("spacecraft", "orbit", "map", "environment")
        )
        if "map" in sections and section is None and spacecraft is None and orbit is None:
            issues.append(
                ("map", "the torque_ratio kind needs a map, or a spacecraft and an orbit (per case), or both")
            )
        if spacecraft is not None and orbit is None and "orbit" in sections:
            issues.append(("orbit", "required with a spacecraft: the altitude at which its ratio is computed"))
        if orbit is not None and spacecraft is None and "spacecraft" in sections:
            issues.append(("spacecraft", "required with an orbit: the spacecraft whose ratio is computed"))
        if section is not None:
            issues += spacecraft_issues(section.spacecraft, "map.spacecraft")
            if environment is not None:
                issues += grid_altitude_issues("map.altitude_km", section.altitude_km, environment.atmosphere, True)
            margins = grid_values(section.relative_margin, triple=True)
            if margins[0] <= 0 or margins[-1] > 0.5:
                issues.append(
                    (
                        "map.relative_margin",
                        f"must lie in (0, 0.5] (the CP inside the box), got {section.relative_margin}",
                    )
                )
            for index, factor in enumerate(section.scale):
                if not 0 < factor <= 100:
                    issues.append((f"map.scale[{index}]", f"must be greater than 0 and at most 100, got {factor:g}"))
            if not section.scale:
                issues.append(("map.scale", "must list at least one size factor, got []"))
        return issues

    def check_study(self, cases):
        maps = [case.study.map for case in cases]
        if any(m != maps[0] for m in maps[1:]):
            return [("map", "must be the same in every case (the map is drawn once)")]
        return []

    def size_estimate(self, cases) -> SizeEstimate:
        """Rows of the map: one per (scale, altitude, relative margin)."""
        section = cases[0].study.map
        if section is None:
            return SizeEstimate()
        rows = (
            float(len(section.scale))
            * grid_size(section.altitude_km, triple=True)
            * grid_size(section.relative_margin, triple=True)
        )
        return SizeEstimate(table_rows=rows, drivers={"rows": "map.relative_margin"})

    def run(self, cases, context: RunContext) -> KindOutputs:
        from aerostab.study.build import box_parameters, circular_flow

        section = cases[0].study.map
        environment = cases[0].study.environment
        tables, npz, summary = {}, {}, {}
        case_rows = [_case_row(case) for case in cases if case.study.spacecraft is not None]
        summary["cases"] = case_rows
        tables["torque_ratio_cases.csv"] = {
            key: np.asarray([row[key] for row in case_rows], dtype=object if key == "label" else float)
            for key in (
                "label",
                "altitude_km",
                "relative_margin",
                "ratio_max_aero_to_max_gravity",
                "relative_margin_boundary",
                "aero_dominates",
            )
        }
        tables["torque_ratio_cases.csv"]["aero_dominates"] = np.asarray(
            [row["aero_dominates"] for row in case_rows], dtype=bool
        )
        if section is not None:
            altitudes_km = grid_values(section.altitude_km, triple=True)
            margins = grid_values(section.relative_margin, triple=True)
            flow = circular_flow(environment.atmosphere, altitudes_km)
            base = box_parameters(resolved_spacecraft_section(section.spacecraft))
            pressure, rate = flow["dynamic_pressure_Pa"], flow["orbital_rate_rad_s"]
            curves, ratio = [], np.empty((len(section.scale), len(altitudes_km), len(margins)))
            for index, factor in enumerate(section.scale):
                size, inertia_x, inertia_n = _scaled(base, factor, section.density_ratio)
                boundary = np.asarray(_boundary(size, inertia_x, inertia_n, base["drag_coefficient"], pressure, rate))
                ratio[index] = np.asarray(
                    _ratio(
                        margins[None, :] * size[0],
                        size,
                        inertia_x,
                        inertia_n,
                        base["drag_coefficient"],
                        pressure[:, None],
                        rate[:, None],
                    )
                )
                curves.append((f"scale {factor:g}", factor, boundary))
            for case in cases:
                if case.study.spacecraft is None:
                    continue
                box = box_parameters(case.study.spacecraft)
                if all(np.array_equal(box[key], base[key]) for key in _BOUNDARY_KEYS):
                    continue  # the same curve as the map's scale 1
                boundary = _boundary(
                    box["size_m"],
                    box["inertia_x_kg_m2"],
                    box["transverse_inertia_kg_m2"],
                    box["drag_coefficient"],
                    pressure,
                    rate,
                )
                curves.append((case.label, 1.0, np.asarray(boundary)))
            tables["torque_ratio_boundary.csv"] = dict(
                curve=np.concatenate([np.full(len(altitudes_km), name, dtype=object) for name, _, _ in curves]),
                scale=np.concatenate([np.full(len(altitudes_km), factor) for _, factor, _ in curves]),
                altitude_km=np.concatenate([altitudes_km for _ in curves]),
                relative_margin_boundary=np.concatenate([boundary for _, _, boundary in curves]),
            )
            npz["torque_ratio_map.npz"] = dict(
                altitude_km=altitudes_km,
                relative_margin=margins,
                scale=np.asarray(section.scale, dtype=float),
                ratio=ratio,
            )
            every_50 = np.isclose(np.mod(altitudes_km, 50.0), 0.0) | np.isclose(np.mod(altitudes_km, 50.0), 50.0)
            summary["map"] = dict(
                spacecraft=section.spacecraft.preset or "custom",
                scales=list(section.scale),
                density_ratio=section.density_ratio,
                boundary_at_altitudes_km={
                    "altitude_km": altitudes_km[every_50].tolist(),
                    **{name: boundary[every_50].tolist() for name, _, boundary in curves[: len(section.scale)]},
                },
            )
        arrays = {f"cases_{k}": v for k, v in tables["torque_ratio_cases.csv"].items()}
        for name, values in npz.get("torque_ratio_map.npz", {}).items():
            arrays[f"map_{name}"] = values
        return KindOutputs(summary=summary, tables=tables, npz=npz, arrays=arrays)

    def plot(self, results_dir):
        from aerostab.plotting.torque_ratio import plot_torque_ratio

        return [plot_torque_ratio(results_dir)]


def _scaled(base: dict, factor: float, density_ratio: float):
    """Sides, J_x and J_n of the base satellite scaled by ``factor`` (same shape; density × ``density_ratio``)."""
    inertia = np.asarray([base["inertia_x_kg_m2"], base["transverse_inertia_kg_m2"]])
    scaled = _scale(base["size_m"], base["mass_kg"], inertia, base["cp_offset_m"], factor, density_ratio)
    inertia_x, inertia_n = np.asarray(scaled.inertia_kg_m2)
    return np.asarray(scaled.size_m), float(inertia_x), float(inertia_n)


def _case_row(case) -> dict:
    from aerostab.study.build import box_parameters, circular_flow

    study = case.study
    box = box_parameters(study.spacecraft)
    flow = circular_flow(
        study.environment.atmosphere,
        [study.orbit.altitude_km],
        mu_m3_s2=study.orbit.mu_m3_s2,
        earth_radius_m=study.orbit.earth_radius_km * 1e3,
    )
    arguments = (
        box["size_m"],
        box["inertia_x_kg_m2"],
        box["transverse_inertia_kg_m2"],
        box["drag_coefficient"],
        float(flow["dynamic_pressure_Pa"][0]),
        float(flow["orbital_rate_rad_s"][0]),
    )
    ratio = float(_ratio(box["cp_offset_m"], *arguments))
    return dict(
        label=case.label,
        altitude_km=float(study.orbit.altitude_km),
        ratio_max_aero_to_max_gravity=ratio,
        relative_margin=box["relative_margin"],
        relative_margin_boundary=float(_boundary(*arguments)),
        aero_dominates=ratio > 1.0,
    )
