"""The ``design:`` section of the ``design_optimisation`` kind and its checks (no JAX).

Variables are dotted keys of the model (:data:`aerostab.design.variables.VARIABLES`) with bounds;
the requirement is ``P(α_max < α*) ≥ p*`` over a horizon; the objective minimises one variable or
a weighted sum, or maximises one (the inverse problem: the largest tolerated tip-off scale).
"""

import itertools
import math
from typing import Literal

import numpy as np

from aerostab.design.variables import INERTIA_AXES, RATE_LAW_OF_VARIABLE, VARIABLES, variable_issues
from aerostab.spacecraft_values import SpacecraftError, check_spacecraft_values
from aerostab.study.cross_checks import altitude_issues, resolve_spacecraft_values
from aerostab.study.errors import format_value
from aerostab.study.schema import (
    MAX_CHUNK_SIZE,
    MAX_HORIZON_S,
    MAX_REALISATIONS,
    MAX_SEED,
    Section,
    option,
)

#: Most design variables (forward mode carries one tangent per variable through every lane).
MAX_VARIABLES = 8
#: Certificates below this many verification realisations are flagged in the summary.
CERTIFICATE_REALISATIONS = 10_000


class VariableBounds(Section):
    """Bounds of one design variable, in the unit its key names, and an optional start."""

    min: float = option(description="Lower bound.")
    max: float = option(description="Upper bound (greater than min).")
    start: float | None = option(
        None,
        description="Where the optimiser starts; default: the study's own value, moved inside the bounds.",
        default_text="the study's value",
    )


class RequirementSection(Section):
    """The requirement P(α_max < α*) ≥ p*, α_max taken over the horizon."""

    alpha_star_deg: float = option(gt=0, lt=180, description="Largest acceptable angle of attack α*.")
    p_star: float = option(gt=0, lt=1, description="Required probability p* of α_max < α*.")
    horizon_s: float = option(
        5400.0,
        gt=0,
        le=MAX_HORIZON_S,
        description="Horizon over which α_max is taken (5400 s: about one orbit); replaces simulation.horizon_s.",
    )


class ObjectiveSection(Section):
    """What the design minimises (one key, or key → weight in the key's unit) or maximises (one key)."""

    minimise: str | dict[str, float] | None = option(
        None,
        description="A variable's key (e.g. the least static margin), or a mapping key → weight: Σ w·value.",
        type_text="key or mapping",
        default_text="none",
    )
    maximise: str | None = option(
        None,
        description="A variable's key, e.g. initial.rates.sigma_deg_s: the largest tolerated tip-off scale.",
        type_text="key",
        default_text="none",
    )


class OptimiserSection(Section):
    """The constrained search on common random numbers (see docs/design.md)."""

    method: Literal["adam", "sgd"] = option("adam", description="optax optimiser of the step along the boundary.")
    learning_rate: float = option(0.05, gt=0, le=1, description="Its learning rate, on variables scaled to [0, 1].")
    iterations: int = option(40, ge=1, le=1000, description="Most iterations (one gradient estimate each).")
    realisations: int = option(
        10_000, ge=100, le=MAX_REALISATIONS, description="Realisations per gradient estimate (the same in every one)."
    )
    seed: int = option(1, ge=0, le=MAX_SEED, description="Seed of the optimiser's realisations.")
    chunk_size: int | None = option(
        None, ge=1, le=MAX_CHUNK_SIZE, description="Lanes per compiled chunk.", default_text="2048"
    )
    temperature_start_deg: float = option(2.0, gt=0, le=90, description="First width τ of the smoothed indicator.")
    temperature_final_deg: float = option(0.5, gt=0, le=90, description="Last width τ (reached by shrinking).")
    temperature_decay: float = option(0.7, gt=0, le=1, description="τ is multiplied by this each iteration.")
    tolerance_probability: float = option(
        0.0005, gt=0, lt=1, description="Stop when |P_τ − p_target| is at most this (at the last τ) ..."
    )
    tolerance_stationarity: float = option(
        0.05, gt=0, le=1, description="... and the objective's gradient along the boundary is at most this."
    )
    trust_radius: float = option(0.2, gt=0, le=1, description="Largest step of a variable, scaled to [0, 1].")
    safety_sigmas: float = option(
        2.0,
        ge=0,
        le=10,
        description="Aim at p* + k·sqrt(p*(1 − p*)/n) (k this, n the realisations), so that an independent "
        "verification confirms the design.",
    )


class VerificationSection(Section):
    """The plain Monte Carlo at the design: exact indicator, its own seed."""

    realisations: int = option(
        20_000,
        ge=100,
        le=MAX_REALISATIONS,
        description="Realisations (≥ 10⁴ for a certificate; fewer are flagged in the summary).",
    )
    seed: int = option(2, ge=0, le=MAX_SEED, description="Seed; must differ from optimiser.seed.")
    tightness_fraction: float = option(
        0.05, gt=0, lt=1, description="The design moved by this fraction toward the cheaper side is verified too."
    )


class BoundaryMapSection(Section):
    """For two variables: the exact P on a grid of the bounds, for the figure (P = p* drawn as a contour)."""

    points: int = option(0, ge=0, le=41, description="Grid points per variable (0: no map).")
    realisations: int = option(2000, ge=100, le=1_000_000, description="Realisations per grid point.")
    seed: int = option(3, ge=0, le=MAX_SEED, description="Seed of the map's realisations.")


class DesignSection(Section):
    """Design variables, requirement, objective, optimiser and verification."""

    mode: Literal["optimise", "sensitivities"] = option(
        "optimise",
        description="`optimise`: the cheapest design that meets the requirement; `sensitivities`: ∂P/∂(each "
        "variable) at the study's values, with a central-difference check.",
    )
    variables: dict[str, VariableBounds] = option(
        description="Dotted key → {min, max, start}. Keys: " + ", ".join(f"`{key}`" for key in VARIABLES) + ".",
        type_text="mapping",
    )
    requirement: RequirementSection = option(description="α*, p* and the horizon.")
    objective: ObjectiveSection = option(default_factory=ObjectiveSection, description="minimise or maximise.")
    optimiser: OptimiserSection = option(default_factory=OptimiserSection, description="The search.")
    verification: VerificationSection = option(default_factory=VerificationSection, description="The check.")
    boundary_map: BoundaryMapSection = option(default_factory=BoundaryMapSection, description="The figure's map.")


def objective_weights(section: DesignSection) -> dict[str, float]:
    """key → weight w of ``f = Σ w·value`` (maximise: −1); empty without an objective."""
    objective = section.objective
    if objective.maximise is not None:
        return {objective.maximise: -1.0}
    if isinstance(objective.minimise, str):
        return {objective.minimise: 1.0}
    return dict(objective.minimise or {})


def _objective_issues(section: DesignSection) -> list[tuple[str, str]]:
    objective, issues = section.objective, []
    given = [name for name in ("minimise", "maximise") if getattr(objective, name) is not None]
    if section.mode == "sensitivities":
        return [(f"design.objective.{name}", "must be left out in mode sensitivities") for name in given]
    if len(given) != 1:
        return [("design.objective", f"give exactly one of minimise and maximise, got {len(given)}")]
    path = f"design.objective.{given[0]}"
    for key, weight in objective_weights(section).items():
        where = path if isinstance(getattr(objective, given[0]), str) else f"{path}.{key}"
        if key not in section.variables:
            issues.append((where, f"names {key!r}, which is not in design.variables ({', '.join(section.variables)})"))
        elif not math.isfinite(weight):
            issues.append((where, f"must be a finite weight, got {format_value(weight)}"))
    if all(weight == 0 for weight in objective_weights(section).values()):
        issues.append((path, "needs a nonzero weight"))
    return issues


def _corner_issues(section: DesignSection, sections) -> list[tuple[str, str]]:
    """Every corner of the bounds must be a spacecraft that exists (and an altitude the atmosphere has)."""
    issues = []
    spacecraft = sections.get("spacecraft")
    keys = [key for key in section.variables if key in INERTIA_AXES or key == "spacecraft.cp_offset_m"]
    if spacecraft is not None and keys:
        values, missing = resolve_spacecraft_values(spacecraft)
        if not missing:
            for corner in itertools.product(*[(section.variables[k].min, section.variables[k].max) for k in keys]):
                trial = dict(values)
                inertia = np.asarray(trial["inertia_kg_m2"], dtype=float)
                inertia = np.diag(inertia) if inertia.shape == (3,) else inertia.copy()
                for key, value in zip(keys, corner, strict=True):
                    if key == "spacecraft.cp_offset_m":
                        trial["cp_offset_m"] = value
                    for axis in INERTIA_AXES.get(key, ()):
                        inertia[axis, axis] = value
                trial["inertia_kg_m2"] = inertia
                try:
                    check_spacecraft_values(**trial)
                except SpacecraftError as error:
                    at = ", ".join(f"{k} = {format_value(v)}" for k, v in zip(keys, corner, strict=True))
                    culprit = next((k for k in keys if k.endswith(error.field)), keys[0])
                    if error.field == "inertia_kg_m2":
                        culprit = next((k for k in keys if k in INERTIA_AXES), culprit)
                    message = f"the bounds reach a spacecraft with {error} (at {at})"
                    issues.append((f"design.variables.{culprit}", message))
                    break
    environment = sections.get("environment")
    if "orbit.altitude_km" in section.variables and environment is not None:
        bounds = section.variables["orbit.altitude_km"]
        issues += altitude_issues(
            "design.variables.orbit.altitude_km", [bounds.min, bounds.max], environment.atmosphere, indexed=False
        )
    return issues


def design_issues(sections) -> list[tuple[str, str]]:
    """Checks of the design section against itself and the model's sections: ``(dotted key, message)``."""
    section = sections.get("design")
    if section is None:
        return []
    if not section.variables:
        return [("design.variables", "must name at least one variable")]
    if len(section.variables) > MAX_VARIABLES:
        return [("design.variables", f"at most {MAX_VARIABLES} variables, got {len(section.variables)}")]
    issues = variable_issues(section.variables)
    if issues:
        return issues
    for key, bounds in section.variables.items():
        path = f"design.variables.{key}"
        if not bounds.min < bounds.max:
            message = f"must be less than max = {format_value(bounds.max)}, got {format_value(bounds.min)}"
            issues.append((f"{path}.min", message))
        elif bounds.start is not None and not bounds.min <= bounds.start <= bounds.max:
            issues.append((f"{path}.start", f"must lie between min and max, got {format_value(bounds.start)}"))
        if key != "spacecraft.cp_offset_m" and bounds.min <= 0:
            issues.append((f"{path}.min", f"must be greater than 0, got {format_value(bounds.min)}"))
    initial = sections.get("initial")
    for key, law in RATE_LAW_OF_VARIABLE.items():
        if key in section.variables and initial is not None and initial.rates.law != law:
            issues.append((f"design.variables.{key}", f"needs initial.rates.law {law}, got {initial.rates.law}"))
    issues += _objective_issues(section)
    optimiser, verification = section.optimiser, section.verification
    if optimiser.temperature_final_deg > optimiser.temperature_start_deg:
        issues.append(("design.optimiser.temperature_final_deg", "must be at most temperature_start_deg"))
    if verification.seed == optimiser.seed:
        issues.append(("design.verification.seed", f"must differ from design.optimiser.seed = {optimiser.seed}"))
    if section.boundary_map.points and len(section.variables) != 2:
        issues.append(("design.boundary_map.points", f"needs exactly 2 variables, got {len(section.variables)}"))
    simulation = sections.get("simulation")
    if simulation is not None and "horizon_s" in simulation.model_fields_set:
        message = "the design_optimisation kind takes the horizon from design.requirement.horizon_s"
        issues.append(("simulation.horizon_s", message))
    if not issues:
        issues += _corner_issues(section, sections)
    return issues
