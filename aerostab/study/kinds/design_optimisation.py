"""Study kind ``design_optimisation``: the cheapest design with P(α_max < α*) ≥ p*, found through the
spatial simulator with gradients and certified by plain Monte Carlo.

Per case (see docs/design.md for the method and its measurements):

1. the model of the case (:func:`aerostab.study.build.build_model`), its tip-off law and the
   design variables of ``design.variables`` (:mod:`aerostab.design.variables`);
2. ``mode: optimise``: :func:`aerostab.design.optimiser.optimise` on ``design.optimiser.realisations``
   common random numbers: α_max and its forward-mode Jacobian per realisation
   (:class:`aerostab.design.problem.DesignProblem`), the sigmoid-smoothed requirement
   (:mod:`aerostab.design.requirement`), restoration onto the boundary plus an optax step along it;
   ``mode: sensitivities``: the study's own design;
3. the sensitivities ∂P/∂θ at the design (the smoothed estimator at the last temperature), and in
   mode sensitivities a central-difference check of them on the same realisations;
4. verification (:func:`aerostab.design.verification.verify_design`): plain Monte Carlo with the
   exact indicator and the verification seed, of the design, of the design moved
   ``tightness_fraction`` toward the cheaper side, and of the planar-law design of (22)/(23)
   (:mod:`aerostab.analytic.design`) where that bound applies;
5. with ``boundary_map.points`` (two variables): the exact P on a grid, for the figure (the
   design problem's Monte Carlo of the map's seed at each point, :mod:`aerostab.design.boundary_map`).

With ``--cluster`` the chunks of the optimiser's evaluations, of the verifications and the map's
points run on the cluster. Each finished case is kept in the run's checkpoint folder, so ``aerostab
run --resume`` after an interruption loads the finished cases and runs only the others.
"""

import math

import numpy as np

from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.kinds.design_sections import DesignSection, design_issues
from aerostab.study.limits import SizeEstimate

OUTPUTS_DOC = """\
- `design_history.csv`: one row per iteration and case: `label, iteration`, the value of each
  variable (column named by its key), `temperature_deg, p_smoothed, p_exact, effective_realisations,
  trust_radius, wall_time_s`.
- `design_verification.csv`: one row per verified design: `label, design` (`optimum`, `best`
  when infeasible, `given` in mode sensitivities, `tightness`, `analytic`), the variables,
  `d_m_per_kg, realisations, seed, probability, ci_low, ci_high, meets_requirement`.
- `design_sensitivities.csv`: `label, variable, value, dP_per_unit, elasticity` (∂P/∂ ln θ),
  `fd_dP_per_unit` (central difference on the same realisations; mode sensitivities).
- `design_boundary_map.csv` (with `boundary_map.points`): `label`, the two variables, `probability`.
- `design_optimisation.png`: the optimiser's path (over the map's P = p* contour for two variables),
  the verified probabilities with their 95 % intervals against p*, or the sensitivities.
- `summary.json`: `cases`: per case `{label, mode, status, message, requirement, p_target, optimum`
  (variable key → value; null unless converged)`, best, d_m_per_kg, verification: {realisations,
  probability, ci_low, ci_high, meets_requirement, seed, certificate}, tightness, analytic_design,
  sensitivities, iterations, realisation_orbits, verification_realisation_orbits, wall_time_s}`.
"""


def study_value(study, key: str) -> float:
    """The study's own value of a design variable, in the unit its key names."""
    from aerostab.study.build import box_parameters

    if key == "orbit.altitude_km":
        return float(study.orbit.altitude_km)
    if key.startswith("initial.rates."):
        return float(getattr(study.initial.rates, key.rsplit(".", 1)[1]))
    box = box_parameters(study.spacecraft)
    if key == "spacecraft.cp_offset_m":
        return box["cp_offset_m"]
    if key == "spacecraft.transverse_inertia_kg_m2":
        return box["transverse_inertia_kg_m2"]
    axis = "xyz".index(key.removeprefix("spacecraft.inertia_")[0])  # spacecraft.inertia_<axis>_kg_m2
    return float(box["inertia_kg_m2"][axis, axis])


def design_value(study, keys, values, key):
    """The value of ``key`` in a design: the design's where it is a variable, else the study's own."""
    return float(values[keys.index(key)]) if key in keys else study_value(study, key)


def design_parameter(study, keys, values) -> float:
    """d = Δx l b/J_n [m/kg] of a design (the study's values where a variable does not set them)."""
    from aerostab.study.build import box_parameters

    box = box_parameters(study.spacecraft)
    dx = design_value(study, keys, values, "spacecraft.cp_offset_m")
    inertia = np.diag(box["inertia_kg_m2"]).copy()
    if "spacecraft.transverse_inertia_kg_m2" in keys:
        inertia[1] = inertia[2] = values[keys.index("spacecraft.transverse_inertia_kg_m2")]
    for axis, name in ((1, "spacecraft.inertia_y_kg_m2"), (2, "spacecraft.inertia_z_kg_m2")):
        if name in keys:
            inertia[axis] = values[keys.index(name)]
    return dx * box["length_m"] * box["width_m"] / (0.5 * (inertia[1] + inertia[2]))


def analytic_design(study, keys, values) -> dict | None:
    """The planar-law design beside the optimum: Δx from (22)/(23) at the design's J_n, H and rate, or
    the largest tolerated rate scale for the design's d (the inverse bound); None where no bound applies."""
    from aerostab.analytic import design
    from aerostab.study.build import box_parameters, circular_flow

    rates = study.initial.rates
    if rates.law not in ("rayleigh", "uniform"):
        return None
    rate_key = "initial.rates.sigma_deg_s" if rates.law == "rayleigh" else "initial.rates.max_deg_s"
    box = box_parameters(study.spacecraft)
    altitude = design_value(study, keys, values, "orbit.altitude_km")
    q = float(
        circular_flow(
            study.environment.atmosphere, [altitude], study.orbit.mu_m3_s2, study.orbit.earth_radius_km * 1e3
        )["dynamic_pressure_Pa"][0]
    )
    requirement = study.design.requirement
    args = (
        requirement.p_star,
        math.radians(requirement.alpha_star_deg),
        math.radians(study.initial.alpha0_deg),
        box["drag_coefficient"],
        q,
    )
    bound = "(22)" if rates.law == "rayleigh" else "(23)"
    d = design_parameter(study, keys, values)
    new = list(values)
    if "spacecraft.cp_offset_m" in keys:
        rate = math.radians(design_value(study, keys, values, rate_key))
        required = (
            design.required_design_parameter_rayleigh
            if rates.law == "rayleigh"
            else (design.required_design_parameter_uniform)
        )
        d_required = float(required(rate, *args))
        dx = d_required / d * design_value(study, keys, values, "spacecraft.cp_offset_m")
        new[keys.index("spacecraft.cp_offset_m")] = dx
        inside = abs(dx) <= 0.5 * box["length_m"]
        return dict(
            bound=bound,
            d_m_per_kg=d_required,
            values=dict(zip(keys, map(float, new), strict=True)),
            inside_box=bool(inside),
            dynamic_pressure_Pa=q,
        )
    if rate_key in keys:
        allowed = design.allowed_sigma_rayleigh if rates.law == "rayleigh" else design.allowed_rate_max_uniform
        new[keys.index(rate_key)] = math.degrees(float(allowed(d, *args)))
        return dict(
            bound=bound,
            d_m_per_kg=d,
            values=dict(zip(keys, map(float, new), strict=True)),
            inside_box=True,
            dynamic_pressure_Pa=q,
        )
    return None


class DesignOptimisationKind(StudyKind):
    name = "design_optimisation"
    description = "the cheapest Δx, J_n, … with P(α_max < α*) ≥ p*, by gradients through the ensemble; MC-verified"
    sections = {"design": DesignSection}
    common_sections = ("spacecraft", "orbit", "environment", "initial", "simulation")
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        return design_issues(sections)

    def size_estimate(self, cases) -> SizeEstimate:
        """Lane-steps of the iterations (one lane per realisation and tangent), the verifications and the map."""
        total = SizeEstimate(
            drivers={"work": "design.optimiser.realisations", "memory": "design.verification.realisations"}
        )
        for case in cases:
            section, simulation = case.study.design, case.study.simulation
            steps = math.ceil(section.requirement.horizon_s / simulation.step_s)
            optimiser, verification = section.optimiser, section.verification
            lanes = optimiser.iterations * optimiser.realisations * (1 + len(section.variables))
            lanes += 3 * verification.realisations + section.boundary_map.points**2 * section.boundary_map.realisations
            total += SizeEstimate(
                lane_steps=float(lanes) * steps,
                memory_bytes=float(max(optimiser.realisations, verification.realisations))
                * 8
                * (4 + len(section.variables)),
                table_rows=optimiser.iterations + section.boundary_map.points**2,
            )
        return total

    def run(self, cases, context: RunContext) -> KindOutputs:
        from aerostab.study.kinds.design_run import design_outputs, run_cases_with_checkpoints

        return design_outputs(run_cases_with_checkpoints(cases, context))

    def plot(self, results_dir):
        from aerostab.plotting.design_optimisation import plot_design_optimisation

        return [plot_design_optimisation(results_dir)]
