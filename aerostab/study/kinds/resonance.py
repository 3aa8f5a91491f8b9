"""Study kind ``resonance``: resonances found in a simulated descent (paper Figs. 4, 5; ``docs/models.md#resonances``).

Per case (one trajectory with fixed initial rates, usually on a decaying orbit):

1. the trajectory in segments of at most ``resonance.segment_s``
   (:func:`aerostab.study.kinds.trajectory.segmented_motion`: memory bounded for multi-day runs),
   α, φ and the altitude every ``simulation.output_step_s``;
2. per α period, measured in the motion (:mod:`aerostab.resonance_detection`): the oscillation
   frequency ω, the mean spin rate λ, the envelope of α and the detunings ``m ω − n λ`` of (17);
3. the jumps of the envelope by more than ``resonance.threshold_deg`` within
   ``resonance.window_orbits`` orbits, each with its altitude and the relation (17) the motion
   dwelt at before it (the smallest median relative detuning over the window before the jump,
   :func:`aerostab.resonance_detection.amplitude_jumps`);
4. the altitudes where the case's initial roll rate ``initial.rates.deg_s.x`` meets each critical
   curve (19)–(21) over the altitudes the run descends through (closed form, circular flow).

Only the per-period table is written (a few hundred rows per day), never the dense history.
Hysteresis rods act when ``environment.torques`` lists ``hysteresis_rods`` (the ``rods`` section, a
geomagnetic field and an epoch): the avoidance case of the paper's recommendation
(``studies/fig4_resonance_avoidance.yaml``). ``environment.torques: [aerodynamic_averaged,
gravity_gradient]`` is the control without the spin-angle-dependent moment that excites (17)
(``studies/fig4_resonance_controls.yaml``).
"""

import math
import sys

import numpy as np
from tqdm import tqdm

from aerostab.study.errors import format_value
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.kinds.magnetic.sections import RodsSection
from aerostab.study.kinds.trajectory import KEPT_STEP_BYTES, MOTION_SAMPLE_BYTES, segment_length_s
from aerostab.study.kinds.values import finite_or_none, nan_if_none
from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import Section, option

#: Relations (17) and the paper's equation of their critical rate.
EQUATION = {"omega=-4lambda": "(19)", "3omega=4lambda": "(19)", "omega=2lambda": "(20)", "omega=4lambda": "(21)"}

OUTPUTS_DOC = """\
- `resonance_periods.csv`: one row per α period (between successive maxima) and case: `label, t_s,
  altitude_km, omega_deg_s, lambda_deg_s, alpha_max_deg, alpha_min_deg` and one column
  `detuning_<relation>_deg_s` per relation (17) (NaN where λ is unresolved).
- `resonance_jumps.csv`: one row per jump: `label, t_s, altitude_km, relation, relative_detuning,
  omega_over_lambda, envelope_before_deg, envelope_after_deg` (`relation`: the relation (17) whose
  relative detuning |m ω − n λ|/(|m| ω) had the smallest median over the window before the jump, if
  below 0.1, else empty; `relative_detuning`: that median; `omega_over_lambda`: the median ω/λ there,
  which names the combination when it is not one of (17)).
- `resonance_curves.csv`: the critical curves (19)–(21) over the altitudes each case descends
  through: `label, altitude_km, relation, omega_xkr_deg_s`.
- `resonance.png`: per case, the envelope of α against time with the altitude (paper Fig. 4), the
  jumps marked; the detunings against altitude with the altitudes where the roll rate meets
  (19)–(21); ω and λ measured in the motion against altitude.
- `resonance_fig5.png`: the critical curves (19)–(21) against altitude (paper Fig. 5) with each
  case's roll rate over the altitudes it descended and its jumps on it.
- `summary.json`: `cases`: per case `{label, roll_rate_deg_s, jumps: [{t_s, altitude_km, relation,
  relative_detuning, omega_over_lambda, envelope_before_deg, envelope_after_deg}], critical_altitudes_km: {relation:
  [km, ...]}, periods, final_altitude_km, alpha_max_deg, failed}`.
"""


#: The keys of a jump, in the order of resonance_jumps.csv (after the label).
JUMP_KEYS = (
    "t_s",
    "altitude_km",
    "relation",
    "relative_detuning",
    "omega_over_lambda",
    "envelope_before_deg",
    "envelope_after_deg",
)


class ResonanceSection(Section):
    """How a jump of the α envelope is recognised, and the grid of the critical curves."""

    threshold_deg: float = option(20.0, gt=0, le=180, description="A jump changes the envelope by more than this ...")
    window_orbits: float = option(3.0, gt=0, le=100, description="... within this many orbits.")
    altitude_step_km: float = option(
        0.1, gt=0, le=10, description="Step of the altitude grid on which the critical curves (19)–(21) are met."
    )
    segment_s: float = option(
        43200.0,
        gt=0,
        le=1e6,
        description="Longest stretch integrated at once: the memory of the kept steps is bounded by it, whatever "
        "the horizon.",
    )


class ResonanceKind(StudyKind):
    name = "resonance"
    description = "resonances in a simulated descent: ω, λ and the detunings of (17) measured, jumps of α (Figs. 4, 5)"
    sections = {"resonance": ResonanceSection, "rods": RodsSection}
    common_sections = ("spacecraft", "orbit", "environment", "initial", "simulation")
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        initial = sections.get("initial")
        if initial is not None and initial.rates.law != "fixed":
            return [
                (
                    "initial.rates.law",
                    f"the resonance kind follows one motion: needs fixed, got {format_value(initial.rates.law)}",
                )
            ]
        return []

    def size_estimate(self, cases) -> SizeEstimate:
        """Steps of each trajectory; memory: one segment's kept steps and the α, φ, altitude samples."""
        total = SizeEstimate(drivers={"work": "simulation.horizon_s", "memory": "simulation.horizon_s"})
        for case in cases:
            simulation = case.study.simulation
            steps = math.ceil(simulation.horizon_s / simulation.step_s)
            _, length = segment_length_s(simulation.horizon_s, case.study.resonance.segment_s)
            kept = math.ceil(1.1 * length / simulation.step_s) + 64
            samples = simulation.horizon_s / simulation.output_step_s + 1
            memory = kept * KEPT_STEP_BYTES + samples * MOTION_SAMPLE_BYTES
            total += SizeEstimate(lane_steps=float(steps), memory_bytes=float(memory))
        return total

    def run(self, cases, context: RunContext) -> KindOutputs:
        show = sys.stderr.isatty() if context.progress is None else bool(context.progress)
        runs = [
            _run_case(case) for case in tqdm(cases, desc="resonance", unit="case", file=sys.stderr, disable=not show)
        ]
        return _outputs(runs)

    def plot(self, results_dir):
        from aerostab.plotting.resonance import plot_resonance, plot_resonance_fig5

        return [plot_resonance(results_dir), plot_resonance_fig5(results_dir)]


def orbit_period_s(orbit) -> float:
    """Period of the circular orbit at the start altitude of an ``orbit`` section [s]."""
    radius_m = orbit.earth_radius_km * 1e3 + orbit.altitude_km * 1e3
    return 2.0 * math.pi * math.sqrt(radius_m**3 / orbit.mu_m3_s2)


def critical_rate_curves(study, altitudes_km) -> dict[str, np.ndarray]:
    """The critical roll rates ω_xkr(H) [°/s] of (19)–(21) at ``altitudes_km`` (closed form, circular flow)."""
    from aerostab.study.build import box_parameters, circular_flow
    from aerostab.study.kinds.critical_rates import critical_curves, fitted_m_nk

    box = box_parameters(study.spacecraft)
    flow = circular_flow(
        study.environment.atmosphere, altitudes_km, study.orbit.mu_m3_s2, study.orbit.earth_radius_km * 1e3
    )
    m_nk = fitted_m_nk(box["side_ratio"])
    _, rates = critical_curves(
        box, flow["dynamic_pressure_Pa"], m_nk, box["inertia_x_kg_m2"] / box["transverse_inertia_kg_m2"]
    )
    return {name: np.rad2deg(np.asarray(value)) for name, value in rates.items()}


def altitude_grid(low_km: float, high_km: float, step_km: float) -> np.ndarray:
    """``step_km``-spaced altitudes from below ``low_km`` to above ``high_km``."""
    return np.arange(math.floor(low_km / step_km) * step_km, high_km + step_km, step_km)


def curves_table(label: str, altitudes_km, curves: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The critical curves as table columns ``label, altitude_km, relation, omega_xkr_deg_s`` (one row per
    altitude and relation)."""
    rows = [(h, name, rate) for name, values in curves.items() for h, rate in zip(altitudes_km, values, strict=True)]
    return dict(
        label=np.full(len(rows), label, dtype=object),
        altitude_km=np.array([r[0] for r in rows], dtype=float),
        relation=np.array([r[1] for r in rows], dtype=object),
        omega_xkr_deg_s=np.array([r[2] for r in rows], dtype=float),
    )


def critical_altitudes(curves: dict[str, np.ndarray], altitudes_km, roll_deg_s) -> dict[str, list[float]]:
    """Where ``roll_deg_s`` meets each critical curve of ``curves`` (:func:`critical_rate_curves` there)."""
    from aerostab.study.kinds.critical_rates import crossing_altitudes

    return {name: crossing_altitudes(altitudes_km, rates, roll_deg_s) for name, rates in curves.items()}


def _run_case(case) -> dict:
    from aerostab.resonance_detection import amplitude_jumps, detunings, motion_frequencies
    from aerostab.study.kinds.trajectory import segmented_motion

    study = case.study
    trajectory = segmented_motion(study, study.resonance.segment_s)
    columns = trajectory["columns"]
    t, altitude = columns["t_s"], columns["altitude_km"]
    finite = np.isfinite(columns["alpha_deg"])
    frequencies = motion_frequencies(
        t[finite], np.deg2rad(columns["alpha_deg"][finite]), np.deg2rad(columns["phi_deg"][finite])
    )
    section = study.resonance
    jumps = amplitude_jumps(frequencies, section.threshold_deg, section.window_orbits * orbit_period_s(study.orbit))
    grid = altitude_grid(float(np.nanmin(altitude)), float(np.nanmax(altitude)), section.altitude_step_km)
    roll = float(study.initial.rates.deg_s.x)
    curves = critical_rate_curves(study, grid)  # once per case: the crossings and the table share them
    return dict(
        label=case.label,
        roll_rate_deg_s=roll,
        periods=dict(
            t_s=frequencies.t_s,
            altitude_km=np.interp(frequencies.t_s, t, altitude),
            omega_deg_s=np.rad2deg(frequencies.omega_rad_s),
            lambda_deg_s=np.rad2deg(frequencies.lambda_rad_s),
            alpha_max_deg=np.rad2deg(frequencies.alpha_max_rad),
            alpha_min_deg=np.rad2deg(frequencies.alpha_min_rad),
            **{f"detuning_{name}_deg_s": np.rad2deg(v) for name, v in detunings(frequencies).items()},
        ),
        jumps=[
            dict(
                t_s=jump.t_s,
                altitude_km=float(np.interp(jump.t_s, t, altitude)),
                relation=jump.relation,
                relative_detuning=finite_or_none(jump.relative_detuning),
                omega_over_lambda=finite_or_none(jump.omega_over_lambda),
                envelope_before_deg=jump.envelope_before_deg,
                envelope_after_deg=jump.envelope_after_deg,
            )
            for jump in jumps
        ],
        critical_altitudes_km=critical_altitudes(curves, grid, roll),
        curves=curves_table(case.label, grid, curves),
        final_altitude_km=trajectory["final_altitude_km"],
        alpha_max_deg=trajectory["alpha_max_deg"],
        failed=trajectory["failed"],
    )


def _outputs(runs) -> KindOutputs:
    periods = {"label": np.concatenate([np.full(len(r["periods"]["t_s"]), r["label"], dtype=object) for r in runs])}
    for name in runs[0]["periods"]:
        periods[name] = np.concatenate([r["periods"][name] for r in runs])
    jump_rows = [(r["label"], jump) for r in runs for jump in r["jumps"]]
    jumps_table = dict(
        label=np.array([label for label, _ in jump_rows], dtype=object),
        **{
            key: np.array(
                [jump[key] if key == "relation" else nan_if_none(jump[key]) for _, jump in jump_rows],
                dtype=object if key == "relation" else float,
            )
            for key in JUMP_KEYS
        },
    )
    cases = [
        dict(
            label=r["label"],
            roll_rate_deg_s=r["roll_rate_deg_s"],
            jumps=r["jumps"],
            critical_altitudes_km=r["critical_altitudes_km"],
            periods=int(len(r["periods"]["t_s"])),
            final_altitude_km=r["final_altitude_km"],
            alpha_max_deg=r["alpha_max_deg"],
            failed=r["failed"],
        )
        for r in runs
    ]
    return KindOutputs(
        summary=dict(n_cases=len(cases), cases=cases),
        tables={
            "resonance_periods.csv": periods,
            "resonance_jumps.csv": jumps_table,
            "resonance_curves.csv": {
                key: np.concatenate([r["curves"][key] for r in runs]) for key in runs[0]["curves"]
            },
        },
    )
