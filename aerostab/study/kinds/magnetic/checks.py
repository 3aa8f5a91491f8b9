"""The checks of the magnetic study kinds' cases and their size estimate, importable without JAX
(:mod:`aerostab.study.kinds.magnetic`)."""

import math

from aerostab.control.defaults import (
    MIN_DELAY_S,
)
from aerostab.study.errors import format_value
from aerostab.study.limits import SizeEstimate, padded
from aerostab.torques.rod_loops import ROD_LOOPS


def kind_issues(kind_name: str, sections: dict) -> list[tuple[str, str]]:
    """Checks of one case that both magnetic kinds make (on the sections that validated)."""
    issues = []
    environment = sections.get("environment")
    if environment is not None and environment.magnetic_field == "none":
        issues.append(
            (
                "environment.magnetic_field",
                f"the {kind_name} kind needs a geomagnetic field ('dipole' or 'igrf'), got 'none'",
            )
        )
    control, magnetometer = sections.get("control"), sections.get("magnetometer")
    simulation, rods = sections.get("simulation"), sections.get("rods")
    if control is not None and magnetometer is not None and control.mode == "bdot":
        bdot, interval = control.bdot, magnetometer.sample_interval_s
        if bdot.dt_measure_s < 2 * interval * (1 - 1e-9):
            issues.append(
                (
                    "control.bdot.dt_measure_s",
                    f"must be at least 2 × magnetometer.sample_interval_s = {format_value(2 * interval)} "
                    f"(3 samples for the quadratic fit), got {format_value(bdot.dt_measure_s)}",
                )
            )
    if control is not None and simulation is not None and control.mode == "none" and magnetometer is not None:
        shortest = 4 * magnetometer.sample_interval_s + MIN_DELAY_S
        if simulation.output_step_s < shortest:
            issues.append(
                (
                    "simulation.output_step_s",
                    f"with control.mode none it is the record interval: must be at least 4 × "
                    f"magnetometer.sample_interval_s + 0.25 = {format_value(shortest)}, "
                    f"got {format_value(simulation.output_step_s)}",
                )
            )
    if control is not None and simulation is not None and control.mode == "bdot":
        bdot = control.bdot
        period = bdot.dt_measure_s + bdot.dt_compute_s + bdot.dt_control_s + bdot.dt_delay_s
        if period > simulation.horizon_s:
            issues.append(
                (
                    "simulation.horizon_s",
                    f"must be at least one control cycle (Δm + Δc + Δctr + Δd = {format_value(period)} s), "
                    f"got {format_value(simulation.horizon_s)}",
                )
            )
    if simulation is not None and simulation.output_step_s > simulation.horizon_s:
        issues.append(
            (
                "simulation.output_step_s",
                f"must be at most horizon_s = {format_value(simulation.horizon_s)}, "
                f"got {format_value(simulation.output_step_s)}",
            )
        )
    if rods is not None:
        if not rods.axes:
            issues.append(
                (
                    "rods.axes",
                    "must name at least one body axis (x, y, z); for no rods leave hysteresis_rods out of "
                    "environment.torques, got []",
                )
            )
        elif len(set(rods.axes)) != len(rods.axes):
            issues.append(("rods.axes", f"must not name an axis twice (per_axis sets rods per axis), got {rods.axes}"))
        if rods.loop_model == "parallelogram" and rods.demagnetising_factor is not None:
            issues.append(
                (
                    "rods.demagnetising_factor",
                    "applies to loop_model flatley_henretty only, got "
                    f"{format_value(rods.demagnetising_factor)} with parallelogram",
                )
            )
        if rods.loop_model == "flatley_henretty":
            if rods.relative_permeability != 1.0:
                issues.append(
                    (
                        "rods.relative_permeability",
                        "applies to loop_model parallelogram only, got "
                        f"{format_value(rods.relative_permeability)} with flatley_henretty",
                    )
                )
            if not rods.saturate:
                issues.append(("rods.saturate", "flatley_henretty always saturates, got false"))
            loop = ROD_LOOPS[rods.material]
            remanence = rods.remanence_T if rods.remanence_T is not None else loop.remanence_T
            saturation = rods.saturation_T if rods.saturation_T is not None else loop.saturation_T
            if not remanence < saturation:
                issues.append(
                    (
                        "rods.remanence_T",
                        f"must be below the saturation B_s = {format_value(saturation)} T for flatley_henretty, "
                        f"got {format_value(remanence)}",
                    )
                )
    return issues


#: Bytes kept per record of each realisation after its chunk (|ω| and α, float64).
RECORD_BYTES = 16
#: Memory allowed for the records of one chunk of lanes [bytes] (rate, α, energy, dipole, time).
CHUNK_MEMORY_BYTES = 400_000_000
#: Bytes of one record of one lane, with room for the integrator's intermediates.
BYTES_PER_RECORD = 160
#: Most lanes in one chunk when montecarlo.chunk_size is not given.
MAX_CHUNK_LANES = 256


def detumbling_size(cases) -> SizeEstimate:
    """Lane-steps, kept records and rows of the magnetic kinds' cases (:mod:`aerostab.study.limits`).

    A control cycle takes one RK4 step per magnetometer sample over Δm and steps of at most
    ``simulation.max_step_s`` over the rest of it; with ``control.mode: none`` the cycle is the
    record interval ``simulation.output_step_s``.
    """
    total = SizeEstimate(
        drivers={
            "work": "montecarlo.realisations",
            "memory": "montecarlo.realisations",
            "rows": "simulation.output_step_s",
        }
    )
    for case in cases:
        study = case.study
        simulation, montecarlo, bdot = study.simulation, study.montecarlo, study.control.bdot
        interval = study.magnetometer.sample_interval_s
        if study.control.mode == "bdot":
            measure, rest = bdot.dt_measure_s, bdot.dt_compute_s + bdot.dt_control_s + bdot.dt_delay_s
        else:
            measure, rest = 4 * interval, max(simulation.output_step_s - 4 * interval, 0.0)
        cycle = measure + rest
        steps_per_cycle = math.ceil(measure / interval) + math.ceil(rest / simulation.max_step_s) + 3
        cycles = math.ceil(simulation.horizon_s / cycle)
        realisations = montecarlo.realisations
        if montecarlo.chunk_size is not None:  # as aerostab.study.kinds.magnetic.runner.chunk_lanes chooses
            chunk = min(montecarlo.chunk_size, realisations)
        else:
            chunk = max(1, min(CHUNK_MEMORY_BYTES // max(1, cycles * BYTES_PER_RECORD), MAX_CHUNK_LANES, realisations))
        total += SizeEstimate(
            lane_steps=float(padded(realisations, montecarlo.chunk_size)) * cycles * steps_per_cycle,
            memory_bytes=float(realisations) * cycles * RECORD_BYTES + float(chunk) * cycles * BYTES_PER_RECORD,
            table_rows=simulation.horizon_s / simulation.output_step_s + 1,
        )
    return total
