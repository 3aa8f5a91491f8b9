"""Running one ``design_optimisation`` case, and the kind's tables and summary (JAX imported inside).

The steps are those of :mod:`aerostab.study.kinds.design_optimisation`; this module builds the
physics objects, calls the optimiser and the verifications, and turns the results into rows.
"""

import json
import math
import pickle
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from aerostab.montecarlo.checkpoints import MANIFEST, check_resumable, dotted_inputs, write_atomically
from aerostab.study.kinds.base import KindOutputs
from aerostab.study.kinds.design_optimisation import analytic_design, design_parameter, design_value, study_value
from aerostab.study.kinds.design_sections import CERTIFICATE_REALISATIONS, objective_weights
from aerostab.study.kinds.values import settings_from_section

#: Relative step of the central-difference check of the sensitivities (of the value, or of the bounds' span).
FD_RELATIVE_STEP = 1e-4


def _settings(optimiser):
    from aerostab.design.optimiser import OptimiserSettings

    return settings_from_section(OptimiserSettings, optimiser)


def _show(context) -> bool:
    return sys.stderr.isatty() if context.progress is None else bool(context.progress)


def _sensitivities(problem, evaluation, keys, values, requirement, temperature, lower, upper, check: bool) -> dict:
    """∂P/∂θ_j (smoothed estimator at ``temperature``), the elasticity θ ∂P/∂θ and, with ``check``,
    the central difference of the same smoothed P on the same realisations."""
    from aerostab.design.requirement import smoothed_probability

    p, gradient, effective = smoothed_probability(
        evaluation.cos_alpha_max, evaluation.jacobian, evaluation.failed, requirement.alpha_star_deg, temperature
    )
    out = {}
    for j, key in enumerate(keys):
        entry = dict(value=float(values[j]), dP_per_unit=float(gradient[j]), elasticity=float(gradient[j] * values[j]))
        if check:
            h = FD_RELATIVE_STEP * (abs(values[j]) if values[j] != 0 else (upper[j] - lower[j]))
            probabilities = []
            for sign in (1.0, -1.0):
                shifted = np.array(values, dtype=float)
                shifted[j] += sign * h
                e = problem.evaluate(shifted, jacobian=False)
                probabilities.append(
                    smoothed_probability(e.cos_alpha_max, None, e.failed, requirement.alpha_star_deg, temperature)[0]
                )
            entry["fd_dP_per_unit"] = float((probabilities[0] - probabilities[1]) / (2.0 * h))
        out[key] = entry
    return dict(
        temperature_deg=float(temperature), p_smoothed=float(p), effective_realisations=float(effective), variables=out
    )


def _tightness_values(keys, values, weights, held, fraction):
    """The design moved ``fraction`` toward the cheaper side along each weighted variable not held by a bound."""
    moved = np.array(values, dtype=float)
    changed = False
    for j, key in enumerate(keys):
        w = weights[j]
        if w != 0 and key not in held:
            moved[j] = values[j] * (1.0 - math.copysign(fraction, w))
            changed = True
    return moved if changed else None


def run_design_case(case, context) -> dict:
    """Optimise (or take) the design of one case, then verify it: a dict of what the tables need."""
    from aerostab.design.optimiser import optimise
    from aerostab.design.problem import DesignProblem
    from aerostab.design.verification import verify_design
    from aerostab.study.build import build_integrator, build_model, build_tip_off

    started = time.perf_counter()
    study, label = case.study, case.label
    section = study.design
    keys = tuple(section.variables)
    bounds = [section.variables[key] for key in keys]
    lower = np.array([b.min for b in bounds])
    upper = np.array([b.max for b in bounds])
    start = np.array(
        [
            b.start if b.start is not None else min(max(study_value(study, key), b.min), b.max)
            for key, b in zip(keys, bounds, strict=True)
        ]
    )
    weights_by_key = objective_weights(section)
    weights = np.array([weights_by_key.get(key, 0.0) for key in keys])
    requirement, optimiser, verification = section.requirement, section.optimiser, section.verification
    model, tip_off = build_model(study), build_tip_off(study.initial)
    integrator = build_integrator(study.simulation)
    horizon = float(requirement.horizon_s)
    problem = DesignProblem(
        model,
        tip_off,
        keys,
        int(optimiser.seed),
        int(optimiser.realisations),
        horizon,
        integrator,
        optimiser.chunk_size,
        executor=context.executor,  # each evaluation's chunks (values and gradients) run on --cluster when given
    )
    show = _show(context)
    result, history = None, []
    if section.mode == "optimise":
        bar = tqdm(total=optimiser.iterations, desc=f"design {label}", unit="it", file=sys.stderr, disable=not show)

        def progress(record):
            bar.update(1)
            bar.set_postfix(P=f"{record.p_smoothed:.4f}", tau=f"{record.temperature_deg:.2f}°", refresh=False)

        with bar:
            result = optimise(
                problem.evaluate,
                keys,
                lower,
                upper,
                start,
                weights,
                requirement.alpha_star_deg,
                requirement.p_star,
                optimiser.realisations,
                _settings(optimiser),
                progress=progress,
            )
        design, history, held = result.values, result.history, result.held
    else:
        design, held = start, {}
    optimiser_orbits = problem.realisation_orbits_simulated
    # the optimiser's last evaluation is at the design itself: its Jacobian gives the sensitivities
    evaluation = result.last_evaluation if result is not None else problem.evaluate(design)
    sensitivities = _sensitivities(
        problem,
        evaluation,
        keys,
        design,
        requirement,
        optimiser.temperature_final_deg,
        lower,
        upper,
        check=section.mode == "sensitivities",
    )

    def verified(values):
        return verify_design(
            model,
            tip_off,
            keys,
            values,
            alpha_star_deg=requirement.alpha_star_deg,
            p_star=requirement.p_star,
            horizon_s=horizon,
            integrator=integrator,
            realisations=verification.realisations,
            seed=verification.seed,
            progress=show,
            executor=context.executor,  # the verification's chunks run on --cluster when given
        )

    designs = []
    main = "given" if result is None else ("best" if result.status == "infeasible" else "optimum")
    designs.append((main, design, verified(design)))
    if result is not None and result.status == "converged":
        moved = _tightness_values(keys, design, weights, held, verification.tightness_fraction)
        if moved is not None:
            designs.append(("tightness", moved, verified(moved)))
    analytic = analytic_design(study, keys, design)
    if analytic is not None and analytic["inside_box"]:
        analytic_values = np.array([analytic["values"][key] for key in keys])
        analytic["verification"] = verified(analytic_values)
        designs.append(("analytic", analytic_values, analytic["verification"]))
    period = problem.orbit_period_s
    verification_orbits = sum(v["realisations"] for _, _, v in designs) * horizon / period
    return dict(
        label=label,
        study=study,
        keys=keys,
        mode=section.mode,
        result=result,
        history=history,
        held=held,
        design=np.asarray(design, dtype=float),
        designs=designs,
        analytic=analytic,
        sensitivities=sensitivities,
        optimiser_orbits=optimiser_orbits,
        verification_orbits=verification_orbits,
        orbit_period_s=period,
        boundary_map=_boundary_map(study, model, tip_off, keys, lower, upper, integrator, show, context.executor),
        wall_time_s=time.perf_counter() - started,
    )


def _boundary_map(study, model, tip_off, keys, lower, upper, integrator, show: bool, executor=None):
    """The exact P on a ``points × points`` grid of the two variables' bounds (None without a map): the
    design problem's Monte Carlo of the map's seed at each point, the points as tasks of ``executor``
    (``--cluster``; :mod:`aerostab.design.boundary_map`)."""
    from aerostab.design.boundary_map import BoundaryMapJob, boundary_map_probabilities
    from aerostab.design.problem import DesignProblem

    settings = study.design.boundary_map
    if not settings.points:
        return None
    x = np.linspace(lower[0], upper[0], settings.points)
    y = np.linspace(lower[1], upper[1], settings.points)
    grid_y, grid_x = np.meshgrid(y, x, indexing="ij")  # rows: the second variable, columns: the first
    problem = DesignProblem(
        model,
        tip_off,
        tuple(keys),
        int(settings.seed),
        int(settings.realisations),
        float(study.design.requirement.horizon_s),
        integrator,
    )
    values = np.column_stack([grid_x.reshape(-1), grid_y.reshape(-1)])
    job = BoundaryMapJob(problem, values, float(study.design.requirement.alpha_star_deg))
    with tqdm(total=x.size * y.size, desc="boundary map", unit="point", file=sys.stderr, disable=not show) as bar:
        probability = boundary_map_probabilities(job, executor, on_point=bar.update)
    return dict(x=x, y=y, probability=probability.reshape(len(y), len(x)), realisations=int(settings.realisations))


def _verification_entry(v: dict) -> dict:
    entry = {k: v[k] for k in ("realisations", "seed", "probability", "ci_low", "ci_high", "meets_requirement")}
    entry["certificate"] = bool(v["realisations"] >= CERTIFICATE_REALISATIONS)
    entry["failed"] = v["failed"]
    entry["alpha_max_deg_q95"] = v["alpha_max_deg_q95"]
    return entry


def _difference_note(entry, analytic, p_star) -> str:
    """Where the planar-law design and the spatial Monte Carlo differ, in one sentence with the reason."""
    verified = analytic.get("verification")
    if verified is None:
        return f"the planar-law design of {analytic['bound']} lies outside the box: not verified"
    text = (
        f"the planar-law design of {analytic['bound']} (d = {analytic['d_m_per_kg']:.4g} m/kg) verifies at "
        f"P = {verified['probability']:.4f} against p* = {p_star:g}"
    )
    rate_keys = [key for key in analytic["values"] if key.startswith("initial.rates.")]
    if entry["status"] == "converged" and verified["probability"] < p_star:
        if rate_keys and "spacecraft.cp_offset_m" not in analytic["values"]:
            key = rate_keys[0]
            found = (entry["optimum"] or {}).get(key)
            text += f"; the spatial optimum tolerates {key.rsplit('.', 1)[1]} = {found:.4g}, the bound claims "
            text += f"{analytic['values'][key]:.4g}"
        else:
            text += f"; the spatial optimum needs d = {entry['d_m_per_kg']:.4g} m/kg"
        text += (
            ". The bound takes the restoring moment "
            "as (4/π)·m0·k_s·sin α, the side faces' term of (2) fitted over a whole turn; at small α the side "
            "faces' moment of (1) grows as sin²α, so the bound overstates the restoring energy between α0 and α* "
            "(docs/design.md)"
        )
    return text


def _case_summary(run) -> dict:
    study, keys, result = run["study"], run["keys"], run["result"]
    requirement = study.design.requirement
    values = dict(zip(keys, map(float, run["design"]), strict=True))
    main_name, _, main = run["designs"][0]
    status = "sensitivities" if result is None else result.status
    entry = dict(
        label=run["label"],
        mode=run["mode"],
        status=status,
        message=result.message if result is not None else "sensitivities at the study's design",
        requirement=dict(
            alpha_star_deg=requirement.alpha_star_deg,
            p_star=requirement.p_star,
            horizon_s=requirement.horizon_s,
            horizon_orbits=requirement.horizon_s / run["orbit_period_s"],
        ),
        p_target=result.p_target if result is not None else None,
        objective=objective_weights(study.design),
        optimum=values if status == "converged" else None,
        best=values if status in ("infeasible", "iterations_exhausted") else None,
        held=run["held"],
        d_m_per_kg=design_parameter(study, keys, run["design"]),
        altitude_km=design_value(study, keys, run["design"], "orbit.altitude_km"),
        verification=_verification_entry(main),
        tightness=None,
        analytic_design=None,
        sensitivities=run["sensitivities"],
        iterations=len(run["history"]),
        realisation_orbits=run["optimiser_orbits"],
        verification_realisation_orbits=run["verification_orbits"],
        wall_time_s=run["wall_time_s"],
    )
    if status == "converged" and not main["meets_requirement"]:
        entry["message"] += (
            f"; the verification does not confirm it (P = {main['probability']:.4f} < p* = {requirement.p_star}): "
            "raise design.optimiser.realisations or safety_sigmas"
        )
    for name, design, v in run["designs"][1:]:
        if name == "tightness":
            entry["tightness"] = dict(
                fraction=study.design.verification.tightness_fraction,
                values=dict(zip(keys, map(float, design), strict=True)),
                verification=_verification_entry(v),
                fails_requirement=not v["meets_requirement"],
            )
    analytic = run["analytic"]
    if analytic is not None:
        entry["analytic_design"] = {k: v for k, v in analytic.items() if k != "verification"}
        if "verification" in analytic:
            entry["analytic_design"]["verification"] = _verification_entry(analytic["verification"])
        if "spacecraft.cp_offset_m" in keys and status == "converged":
            entry["analytic_design"]["d_ratio_mc_to_bound"] = entry["d_m_per_kg"] / analytic["d_m_per_kg"]
        entry["analytic_design"]["note"] = _difference_note(entry, analytic, requirement.p_star)
    return entry


_CASE_FILE = "case.pkl"


def _case_values(case) -> dict:
    return case.study.model_dump(mode="json")


def run_cases_with_checkpoints(cases, context) -> list[dict]:
    """:func:`run_design_case` for every case, each finished case kept in ``checkpoint_dir/<index>/``.

    With ``--resume`` every case's checkpoint is checked against the study first (a changed case is
    refused, naming the keys that differ), then the finished cases are loaded and only the others
    run. A case is the unit: an interrupted case starts again (its iterations take seconds).
    """
    folders = [Path(context.checkpoint_dir) / str(index) for index in range(len(cases))]
    if context.resume:
        for folder, case in zip(folders, cases, strict=True):
            check_resumable(folder, _case_values(case))
    runs = []
    for folder, case in zip(folders, cases, strict=True):
        saved = folder / _CASE_FILE
        if context.resume and saved.is_file():
            try:
                runs.append({**pickle.loads(saved.read_bytes()), "study": case.study})
                continue
            except (OSError, pickle.UnpicklingError, EOFError, AttributeError) as error:
                print(f"aerostab: {saved} cannot be read ({error}); the case runs again", file=sys.stderr)
        run = run_design_case(case, context)
        folder.mkdir(parents=True, exist_ok=True)
        manifest = {"format": "aerostab-design-checkpoint/1", "inputs": dotted_inputs(_case_values(case))}
        write_atomically(folder / MANIFEST, json.dumps(manifest, sort_keys=True).encode())
        # the study's model class is made at run time (not picklable): the case gives it back on load
        write_atomically(saved, pickle.dumps({key: value for key, value in run.items() if key != "study"}))
        runs.append(run)
    return runs


def design_outputs(per_case) -> KindOutputs:
    """Summary, tables and the figure's inputs of every case."""
    all_keys = list(dict.fromkeys(key for run in per_case for key in run["keys"]))

    def columns(rows_keys, rows_values):
        return {key: np.array([values.get(key, np.nan) for values in rows_values]) for key in rows_keys}

    history_rows, verification_rows, sensitivity_rows, map_rows = [], [], [], []
    for run in per_case:
        for record in run["history"]:
            history_rows.append((run["label"], record, dict(zip(run["keys"], record.values, strict=True))))
        for name, design, v in run["designs"]:
            values = dict(zip(run["keys"], map(float, design), strict=True))
            d = design_parameter(run["study"], run["keys"], design)
            verification_rows.append((run["label"], name, values, d, v))
        for key, s in run["sensitivities"]["variables"].items():
            sensitivity_rows.append((run["label"], key, s))
        if run["boundary_map"] is not None:
            m = run["boundary_map"]
            for i, y in enumerate(m["y"]):
                for j, x in enumerate(m["x"]):
                    map_rows.append((run["label"], {run["keys"][0]: x, run["keys"][1]: y}, m["probability"][i, j]))
    tables = {}
    if history_rows:
        tables["design_history.csv"] = dict(
            label=np.array([r[0] for r in history_rows], dtype=object),
            iteration=np.array([r[1].iteration for r in history_rows]),
            **columns(all_keys, [r[2] for r in history_rows]),
            temperature_deg=np.array([r[1].temperature_deg for r in history_rows]),
            p_smoothed=np.array([r[1].p_smoothed for r in history_rows]),
            p_exact=np.array([r[1].p_exact for r in history_rows]),
            effective_realisations=np.array([r[1].effective_realisations for r in history_rows]),
            trust_radius=np.array([r[1].trust_radius for r in history_rows]),
            wall_time_s=np.array([r[1].wall_time_s for r in history_rows]),
        )
    tables["design_verification.csv"] = dict(
        label=np.array([r[0] for r in verification_rows], dtype=object),
        design=np.array([r[1] for r in verification_rows], dtype=object),
        **columns(all_keys, [r[2] for r in verification_rows]),
        d_m_per_kg=np.array([r[3] for r in verification_rows]),
        **{
            name: np.array([r[4][name] for r in verification_rows])
            for name in ("realisations", "seed", "probability", "ci_low", "ci_high", "meets_requirement")
        },
    )
    tables["design_sensitivities.csv"] = dict(
        label=np.array([r[0] for r in sensitivity_rows], dtype=object),
        variable=np.array([r[1] for r in sensitivity_rows], dtype=object),
        value=np.array([r[2]["value"] for r in sensitivity_rows]),
        dP_per_unit=np.array([r[2]["dP_per_unit"] for r in sensitivity_rows]),
        elasticity=np.array([r[2]["elasticity"] for r in sensitivity_rows]),
        fd_dP_per_unit=np.array([r[2].get("fd_dP_per_unit", np.nan) for r in sensitivity_rows]),
    )
    if map_rows:
        tables["design_boundary_map.csv"] = dict(
            label=np.array([r[0] for r in map_rows], dtype=object),
            **columns(list(dict.fromkeys(k for r in map_rows for k in r[1])), [r[1] for r in map_rows]),
            probability=np.array([r[2] for r in map_rows]),
        )
    entries = [_case_summary(run) for run in per_case]
    seeds = {}
    for run in per_case:
        section = run["study"].design
        seeds[run["label"]] = dict(optimiser=section.optimiser.seed, verification=section.verification.seed)
    return KindOutputs(summary=dict(n_cases=len(entries), cases=entries), tables=tables, seeds=seeds)
