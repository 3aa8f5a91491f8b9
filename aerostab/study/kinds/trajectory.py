"""Study kind ``trajectory``: one realisation per case, its motion tabulated over the horizon.

Each case is one spatial simulation (:func:`aerostab.simulate.simulate`, RK4 landing on
face crossings, every step kept) from the given α0 and *fixed* initial rates. The motion is
sampled on the output grid by cubic Hermite dense output
(:func:`aerostab.simulate.interpolate_history`); α and φ come from
:func:`aerostab.dynamics.angle_of_attack_and_spin` at each grid state. ``alpha_max_deg`` is
the integrator's maximum over the motion itself (a cubic in cos α on every step), so it is
at least the maximum of the tabulated α.

One jitted callable serves every case: ``horizon_s``, the integrator settings and
``keep_history`` are static, the physical parameters are traced, so cases that differ only
in values (altitude, inertia, α0, rates, …) compile once.
"""

import functools
import math
import sys

import numpy as np
from tqdm import tqdm

from aerostab.study.errors import format_value
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.kinds.values import finite_or_none, nan_if_none
from aerostab.study.limits import SizeEstimate


@functools.cache
def _compiled():
    """``(simulate, α and φ of many states)``: the only jitted simulation of this kind, reused across cases and
    studies of a process (JAX is imported when a study runs, not when one is validated)."""
    import equinox as eqx

    from aerostab import compilation
    from aerostab.dynamics import angle_of_attack_and_spin
    from aerostab.simulate import simulate

    return compilation.filter_jit(simulate), eqx.filter_jit(
        eqx.filter_vmap(angle_of_attack_and_spin, in_axes=(None, 0))
    )


#: Keeping every step costs ~0.2 kB per step (state, rate, time); beyond this, use another kind.
KEPT_STEP_BYTES = 200
MAX_KEPT_STEPS = 4_000_000
#: Rows of trajectory.csv per case.
MAX_OUTPUT_POINTS = 2_000_000

TRAJECTORY_COLUMNS = ("t_s", "alpha_deg", "phi_deg", "wx_deg_s", "wy_deg_s", "wz_deg_s", "altitude_km")

OUTPUTS_DOC = """\
- `trajectory.csv`: columns `t_s, alpha_deg, phi_deg, wx_deg_s, wy_deg_s, wz_deg_s, altitude_km`
  on the output grid (0, `output_step_s`, …, `horizon_s`), and a last column `case` (the label)
  when the study has several cases. `alpha_deg` is the spatial angle of attack α, `phi_deg` the
  spin angle φ (docs/models.md#spacecraft-and-frames), `wx_deg_s, wy_deg_s, wz_deg_s` the body rates ω_B **relative to
  inertial space** in body axes (not relative to the orbital frame), `altitude_km` the altitude.
- `trajectory_cases.csv`: one row per case: `label, alpha_max_deg, alpha_max_time_s, crossings,
  unlocated_crossings, failed, final_wx_deg_s, final_wy_deg_s, final_wz_deg_s, final_altitude_km`.
- `trajectory.png`: α(t) with α_max marked, and ω_x, ω_y, ω_z over time, one line per case.
- `summary.json`: `alpha_max_deg`, `alpha_max_time_s` and `alpha_max_case` (the largest α_max
  over the cases that did not fail, and its case), `failed_cases`, and `cases`: a list of
  `{label, alpha_max_deg, alpha_max_time_s, crossings, unlocated_crossings, failed,
  failed_time_s, final_rates_deg_s: {x, y, z}, final_altitude_km}` (final rates relative to
  inertial space). `alpha_max_deg` is the maximum over the motion itself (at least the
  maximum of the tabulated α). A failed realisation (non-finite state, e.g. a decaying orbit
  that left the atmosphere's range) is reported, not dropped: `failed: true`, `failed_time_s`
  the first step time with a non-finite state, null α_max, NaN rows in the tables from then on.
"""


def output_grid(horizon_s: float, output_step_s: float) -> np.ndarray:
    """0, Δ, 2Δ, … up to the horizon, which is always the last point."""
    n = math.floor(horizon_s / output_step_s + 1e-9)
    grid = np.arange(n + 1) * output_step_s
    if horizon_s - grid[-1] > 1e-9 * max(1.0, horizon_s):
        grid = np.append(grid, horizon_s)
    return grid


class TrajectoryKind(StudyKind):
    name = "trajectory"
    description = "one realisation per case: α(t), φ(t), body rates and altitude over the horizon"
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        issues = []
        initial = sections.get("initial")
        if initial is not None and initial.rates.law != "fixed":
            issues.append(
                (
                    "initial.rates.law",
                    "the trajectory kind needs 'fixed' (random tip-offs are for alpha_max_cdf), "
                    f"got {format_value(initial.rates.law)}",
                )
            )
        simulation = sections.get("simulation")
        if simulation is not None:
            steps = simulation.horizon_s / simulation.step_s
            if steps > MAX_KEPT_STEPS:
                issues.append(
                    (
                        "simulation.horizon_s",
                        f"the trajectory kind keeps every step: horizon_s / step_s must be at most {MAX_KEPT_STEPS}, "
                        f"got {format_value(simulation.horizon_s)} / {format_value(simulation.step_s)}",
                    )
                )
            points = simulation.horizon_s / simulation.output_step_s
            if points > MAX_OUTPUT_POINTS:
                issues.append(
                    (
                        "simulation.output_step_s",
                        f"horizon_s / output_step_s must be at most {MAX_OUTPUT_POINTS} rows per case, "
                        f"got {format_value(simulation.output_step_s)}",
                    )
                )
        return issues

    def size_estimate(self, cases) -> SizeEstimate:
        """One lane per case: its steps, every step kept (:data:`KEPT_STEP_BYTES`), its output rows."""
        total = SizeEstimate(drivers={"work": "cases", "memory": "cases", "rows": "cases"})
        for case in cases:
            simulation = case.study.simulation
            steps = math.ceil(simulation.horizon_s / simulation.step_s)
            total += SizeEstimate(
                lane_steps=float(steps),
                memory_bytes=float(steps) * KEPT_STEP_BYTES,
                table_rows=simulation.horizon_s / simulation.output_step_s + 1,
            )
        return total

    def run(self, cases, context: RunContext) -> KindOutputs:
        per_case = []
        bar = tqdm(
            cases,
            desc="trajectory",
            unit="case",
            file=sys.stderr,
            disable=None if context.progress is None else not context.progress,
        )
        for case in bar:
            per_case.append(run_trajectory_case(case.study))
        return _outputs([case.label for case in cases], per_case)

    def plot(self, results_dir):
        from aerostab.plotting.trajectory import plot_trajectory

        return [plot_trajectory(results_dir)]


def _case_start(study):
    """``(model, y0, integrator)`` of one case with fixed initial rates."""
    from aerostab.study.build import build_integrator, build_model, initial_state_vector

    model = build_model(study)
    rates = study.initial.rates.deg_s
    y0 = initial_state_vector(model, study.initial, [rates.x, rates.y, rates.z])
    return model, y0, build_integrator(study.simulation)


def run_trajectory_case(study) -> dict:
    """One case's trajectory (fixed initial rates): the dense output columns and its reductions."""
    import jax

    from aerostab.simulate import interpolate_history

    simulate, alpha_and_spin = _compiled()
    model, y0, integrator = _case_start(study)
    simulation = study.simulation
    result = simulate(model, y0, float(simulation.horizon_s), integrator, keep_history=True)
    result = jax.device_get(result)
    t_s = output_grid(float(simulation.horizon_s), float(simulation.output_step_s))
    dense = interpolate_history(result.history_t_s, result.history_state, result.history_rate, t_s)
    alpha_rad, phi_rad = jax.device_get(alpha_and_spin(model, dense))
    failed = bool(result.failed)
    failed_time_s = None
    if failed:
        finite = np.all(np.isfinite(np.asarray(result.history_state)), axis=1)
        failed_time_s = float(np.asarray(result.history_t_s)[np.argmin(finite)])
    final_rates = np.rad2deg(np.asarray(result.final_state[4:7]))
    return dict(
        columns=dict(
            t_s=t_s,
            alpha_deg=np.rad2deg(np.asarray(alpha_rad)),
            phi_deg=np.rad2deg(np.asarray(phi_rad)),
            wx_deg_s=np.rad2deg(dense[:, 4]),
            wy_deg_s=np.rad2deg(dense[:, 5]),
            wz_deg_s=np.rad2deg(dense[:, 6]),
            altitude_km=dense[:, 7] / 1e3,
        ),
        alpha_max_deg=None if failed else finite_or_none(np.rad2deg(result.alpha_max_rad)),
        alpha_max_time_s=None if failed else finite_or_none(result.alpha_max_time_s),
        crossings=int(result.crossings),
        unlocated_crossings=int(result.unlocated_crossings),
        failed=failed,
        failed_time_s=failed_time_s,
        final_rates_deg_s=dict(zip("xyz", (finite_or_none(v) for v in final_rates), strict=True)),
        final_altitude_km=finite_or_none(result.final_state[7] / 1e3),
    )


#: Bytes kept per output sample by :func:`segmented_motion` (t, α, φ, altitude as float64).
MOTION_SAMPLE_BYTES = 32


def segment_length_s(horizon_s: float, max_segment_s: float) -> tuple[int, float]:
    """``(count, length)`` of equal segments of at most ``max_segment_s`` that cover the horizon."""
    count = max(1, math.ceil(horizon_s / max_segment_s - 1e-9))
    return count, horizon_s / count


def segmented_motion(study, max_segment_s: float) -> dict:
    """One case's α, φ and altitude on the output grid, integrated in segments of at most ``max_segment_s``.

    Memory stays bounded for multi-day runs: only one segment's steps are kept at a time (about
    :data:`KEPT_STEP_BYTES` each), and of the motion only ``t, α, φ, altitude`` per output sample
    (:data:`MOTION_SAMPLE_BYTES`). The segments have one length, so ``simulate`` compiles once; each
    starts from the last state of the one before (a restart of the step sequence at the boundary,
    which changes the motion by the integrator's truncation error only). ``alpha_max_deg`` is the
    largest of the segments' maxima over the motion itself. A segment whose state turns non-finite
    ends the run: ``failed`` with the columns cut there.
    """
    import jax
    import jax.numpy as jnp

    from aerostab.simulate import interpolate_history

    simulate, alpha_and_spin = _compiled()
    model, y, integrator = _case_start(study)
    simulation = study.simulation
    horizon = float(simulation.horizon_s)
    count, length = segment_length_s(horizon, max_segment_s)
    grid = output_grid(horizon, float(simulation.output_step_s))
    rows = int(np.max(np.bincount(np.minimum((grid / length).astype(int), count - 1))))
    parts = {name: [] for name in ("t_s", "alpha_deg", "phi_deg", "altitude_km")}
    alpha_max, alpha_max_time, failed = -np.inf, None, False
    for index in range(count):
        t0 = index * length
        result = jax.device_get(simulate(model, y, length, integrator, keep_history=True, t0_s=jnp.asarray(t0)))
        last = index == count - 1
        t_out = grid[(grid >= t0) & ((grid < t0 + length) | last)]
        if bool(result.failed):
            failed = True
            finite = np.all(np.isfinite(np.asarray(result.history_state)), axis=1)
            t_out = t_out[t_out < np.asarray(result.history_t_s)[np.argmin(finite)]]
        if t_out.size:
            dense = interpolate_history(result.history_t_s, result.history_state, result.history_rate, t_out)
            padded = np.concatenate([dense, np.repeat(dense[-1:], rows - len(dense), axis=0)])  # one compiled shape
            alpha_rad, phi_rad = (np.asarray(v)[: len(dense)] for v in jax.device_get(alpha_and_spin(model, padded)))
            for name, values in zip(
                parts, (t_out, np.rad2deg(alpha_rad), np.rad2deg(phi_rad), dense[:, 7] / 1e3), strict=True
            ):
                parts[name].append(values)
        if failed:
            break
        if float(result.alpha_max_rad) > alpha_max:
            alpha_max, alpha_max_time = float(result.alpha_max_rad), float(result.alpha_max_time_s)
        y = result.final_state
    columns = {name: np.concatenate(values) if values else np.empty(0) for name, values in parts.items()}
    return dict(
        columns=columns,
        alpha_max_deg=None if failed else finite_or_none(np.rad2deg(alpha_max)),
        alpha_max_time_s=None if failed else alpha_max_time,
        failed=failed,
        final_altitude_km=finite_or_none(columns["altitude_km"][-1]) if columns["altitude_km"].size else None,
        segments=count,
    )


def _outputs(labels, per_case) -> KindOutputs:
    case_summaries = [
        dict(
            label=label,
            alpha_max_deg=run["alpha_max_deg"],
            alpha_max_time_s=run["alpha_max_time_s"],
            crossings=run["crossings"],
            unlocated_crossings=run["unlocated_crossings"],
            failed=run["failed"],
            failed_time_s=run["failed_time_s"],
            final_rates_deg_s=run["final_rates_deg_s"],
            final_altitude_km=run["final_altitude_km"],
        )
        for label, run in zip(labels, per_case, strict=True)
    ]
    finished = [case for case in case_summaries if case["alpha_max_deg"] is not None]
    worst = max(finished, key=lambda case: case["alpha_max_deg"]) if finished else None
    summary = dict(
        alpha_max_deg=worst["alpha_max_deg"] if worst else None,
        alpha_max_time_s=worst["alpha_max_time_s"] if worst else None,
        alpha_max_case=worst["label"] if worst else None,
        n_cases=len(case_summaries),
        failed_cases=sum(case["failed"] for case in case_summaries),
        cases=case_summaries,
    )

    table = {name: np.concatenate([run["columns"][name] for run in per_case]) for name in TRAJECTORY_COLUMNS}
    if len(per_case) > 1:
        table["case"] = np.concatenate(
            [
                np.full(len(run["columns"]["t_s"]), label, dtype=object)
                for label, run in zip(labels, per_case, strict=True)
            ]
        )
    cases_table = dict(
        label=np.array(labels, dtype=object),
        alpha_max_deg=np.array([nan_if_none(c["alpha_max_deg"]) for c in case_summaries]),
        alpha_max_time_s=np.array([nan_if_none(c["alpha_max_time_s"]) for c in case_summaries]),
        crossings=np.array([c["crossings"] for c in case_summaries]),
        unlocated_crossings=np.array([c["unlocated_crossings"] for c in case_summaries]),
        failed=np.array([c["failed"] for c in case_summaries]),
        **{
            f"final_w{axis}_deg_s": np.array([nan_if_none(c["final_rates_deg_s"][axis]) for c in case_summaries])
            for axis in "xyz"
        },
        final_altitude_km=np.array([nan_if_none(c["final_altitude_km"]) for c in case_summaries]),
    )

    # arrays for the Python API: [n_cases, n_points], padded with NaN where cases differ in length
    longest = max(len(run["columns"]["t_s"]) for run in per_case)
    arrays = {"case_labels": np.array(labels)}
    for name in TRAJECTORY_COLUMNS:
        stacked = np.full((len(per_case), longest), np.nan)
        for i, run in enumerate(per_case):
            stacked[i, : len(run["columns"][name])] = run["columns"][name]
        arrays[name] = stacked
    arrays["alpha_max_deg"] = cases_table["alpha_max_deg"]
    arrays["alpha_max_time_s"] = cases_table["alpha_max_time_s"]
    return KindOutputs(
        summary=summary,
        tables={"trajectory.csv": table, "trajectory_cases.csv": cases_table},
        arrays=arrays,
    )
