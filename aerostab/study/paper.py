"""Where the gallery's studies and the paper differ: the paper's number, ours, and the reason (no JAX).

Each gallery study that reproduces a number of Belokonov, Timbai & Nikolaev (2018) lists it here,
keyed by the study's ``name``. :func:`differences` reads our value from the study's own summary, so
``summary.json`` always pairs the paper's number with what this run computed; the runner adds the
list as ``differences_from_paper`` when the study runs as written (no ``--set`` overrides: with
other inputs the paper's number does not apply). The README's section "Differences from the
paper" gives the same list.
"""

from collections.abc import Callable
from typing import Any, NamedTuple


class Difference(NamedTuple):
    """One number of the paper against ours: ``ours(summary)`` reads our value from the summary."""

    quantity: str
    paper: Any
    ours: Callable[[dict], Any]
    reason: str


def _case(summary: dict, label: str) -> dict:
    return next(case for case in summary["cases"] if case["label"] == label)


def _satellite(summary: dict, label: str) -> dict:
    return next(s for s in summary["satellites"] if s["label"] == label)


def _damping_quantiles(summary: dict, omega0_deg_s: float, measure_s: float, control_s: float) -> dict:
    """Median and 5–95 % damping time [s] of the case at that initial rate and cyclogram."""
    case = next(
        c
        for c in summary["cases"]
        if c["omega0_deg_s"] == omega0_deg_s and (c["dt_measure_s"], c["dt_control_s"]) == (measure_s, control_s)
    )
    quantiles = case["damping_time_s_quantiles"]
    return {"median": case["damping_time_s"], "q05": quantiles["0.05"], "q95": quantiles["0.95"]}


#: Why our B-dot damping times are on another scale than the paper's.
_TIME_SCALE_REASON = (
    "The paper does not state its dipole limit, gain, compute interval, sample rate or damping "
    "threshold; ours (0.1 A·m² per axis, 2e4 A·m²·s/T, 0.1 s, 20 Hz, 2 °/s) are assumptions, and the "
    "dipole limit sets the time scale (the damping time from a fast tumble scales about as "
    "J ω0/(m B)). A limit of 0.04–0.05 A·m² puts our times on the paper's ranges at 10, 40 and 90 °/s "
    "(bdot_calibration)."
)


def _altitude_lost_ratio(summary: dict, first: str, second: str) -> float:
    start = summary["altitude0_km"]
    lost = [start - _satellite(summary, label)["altitude_after_days"] for label in (first, second)]
    return lost[0] / lost[1]


_DECAY_REASON = (
    "The ratios follow the ballistic coefficients σ = c0 A/m. The paper gives no areas for Aist-2D and "
    "Mikhailo Lomonosov; ours are estimates (summary: satellites[].source). The paper's 5.8/2.5 implies "
    "σ(Aist-2D) ≈ 2.3 σ(Lomonosov) where our mass-scaled estimate gives 1.08: unexplained without the "
    "paper's areas."
)

DIFFERENCES: dict[str, list[Difference]] = {
    "fig1-orbit-decay": [
        Difference(
            "altitude lost in 22 months from 486 km, SamSat-218D (stabilised) / Aist-2D",
            2.5,
            lambda s: _altitude_lost_ratio(s, "SamSat-218D, stabilised", "Aist-2D"),
            _DECAY_REASON,
        ),
        Difference(
            "altitude lost in 22 months from 486 km, SamSat-218D (stabilised) / Mikhailo Lomonosov",
            5.8,
            lambda s: _altitude_lost_ratio(s, "SamSat-218D, stabilised", "Mikhailo Lomonosov"),
            _DECAY_REASON,
        ),
        Difference(
            "lifetime of a tumbling SamSat-218D from 486 km [months]",
            "the 3U decays over the whole 22 months of Fig. 1",
            lambda s: _satellite(s, "SamSat-218D, tumbling")["lifetime_days"] / 30.44,
            "Tumbling (A = surface/4 = 0.035 m²) the 3U has 3.5× the ballistic coefficient of the nose-first "
            "one and re-enters within a year; the paper's curve fits a stabilised 3U. Which attitude the "
            "paper assumed it does not say: unexplained.",
        ),
    ],
    "fig2-torque-ratio": [
        Difference(
            "M_a/M_g of SamSat-QB50 at 405 km",
            10,
            lambda s: _case(s, "SamSat-QB50")["ratio_max_aero_to_max_gravity"],
            "The ratio is linear in Δx. The deployed Δx = 0.055 m gives 23.5; the stowed Δx = 0.02 m gives 8.5 "
            "(aerostab run studies/fig2_torque_ratio.yaml --set spacecraft.cp_offset_m=0.02), and 10 needs "
            "Δx ≈ 0.023 m. The paper likely used the stowed configuration (the satellite flies as a 2U until "
            "it deploys its stabiliser); it states no Δx for this number.",
        ),
    ],
    "fig4-resonance": [
        Difference(
            "altitude of the amplitude jump of SamSat-218D at ω_x = 0.4 °/s from 270 km [km]",
            "at the critical altitude of (19): 266.9 km (Fig. 5)",
            lambda s: _case(s, "roll 0.4 °/s")["jumps"][0]["altitude_km"],
            "The closed form (19) uses the sinusoidal fit (7) of the moment and the small-amplitude "
            "frequencies (15), (16). Measured in the motion, the detuning 3ω − 4λ (median per 0.5 km) crosses "
            "zero at about 265.7 km, 1.2 km below 266.9 km; the jump follows 0.8 km (about 2.5 orbits) later, "
            "attributed to 3ω = 4λ (relative detuning 0.009 before it). The step does not move it (5e-8 km "
            "from h = 2 s to 0.5 s, fig4_resonance_controls).",
        ),
    ],
    "bdot-paper-table": [
        Difference(
            "B-dot damping time at 90 °/s with the paper's (Δm, Δctr) = (1.5 s, 1 s) [s]",
            "23000–47000",
            lambda s: _damping_quantiles(s, 90.0, 1.5, 1.0),
            _TIME_SCALE_REASON,
        ),
    ],
    "bdot-10-and-90": [
        Difference(
            "B-dot damping time from 90 °/s with the flight cyclogram (Δm, Δctr) = (1.5 s, 1 s) [s] (Fig. 12)",
            "23000–47000",
            lambda s: _damping_quantiles(s, 90.0, 1.5, 1.0),
            _TIME_SCALE_REASON,
        ),
    ],
    "bdot-damping-table": [
        Difference(
            "recommended cyclogram (Δm, Δctr) [s] at 10, 40 and 90 °/s",
            {"10": [3.0, 4.0], "40": [2.0, 3.0], "90": [1.5, 1.0]},
            lambda s: {
                f"{r['omega0_deg_s']:g}": [r["dt_measure_s"], r["dt_control_s"]]
                for r in s["recommended"]
                if r["omega0_deg_s"] in (10.0, 40.0, 90.0)
            },
            "Ours is the cell with the shortest median damping time over 30 tip-off directions (with noise) "
            "that never spins up, on a grid of 17 cyclograms that holds the paper's five; the paper does not "
            "say how it ranked its candidates or over how many runs. Cells within their 5–95 % ranges of each "
            "other are not distinguished by 30 realisations (damping_table.md gives the ranges).",
        ),
    ],
    "fig8-magnetometer-coupling": [
        Difference(
            "smallest delay Δd after switching the coils off [s] (Fig. 8)",
            "0.25",
            lambda s: {
                "residual_below_one_lsb": s["delay_residual_below_lsb_s"],
                "bias_below_noise": s["delay_bias_below_noise_s"],
            },
            "The LSB delay agrees by construction: the coils' decay time τ_d = 0.035 s is not measured but was "
            "chosen so that the residual of the saturated 0.1 A·m² dipole falls below one LSB within 0.25 s. "
            "With our sensor model the noise of the Ḃ estimate alone would allow a shorter delay (the bias "
            "falls below it earlier); every delay here is proportional to τ_d (docs/magnetometer-coupling.md).",
        ),
    ],
    "hysteresis-rods": [
        Difference(
            "trim angle with the rods alone from 0.5 °/s [°] (Fig. 13)",
            "about 8",
            lambda s: _case(s, "rods alone from 0.5 °/s")["trim_angle_deg"],
            "Read as the median α over the last orbit (12 orbits after the start): the level about which α "
            "swings, not its peaks (settling_angle_deg is the largest α there). The rods, their loop and the "
            "starting attitude are ours (the study file); the paper gives only the figure.",
        ),
        Difference(
            "residual rate with the rods alone [°/s] (Fig. 13)",
            "about 0.2",
            lambda s: _case(s, "rods alone from 0.5 °/s")["residual_rate_deg_s"],
            "Ours is the mean inertial |ω| over the last orbit, close to the orbital rate (0.065 °/s) that a "
            "satellite following the flow keeps. How the paper reads its 0.2 °/s (which frame, which part of "
            "the run) is not stated: unexplained.",
        ),
    ],
    "resonance-map": [
        Difference(
            "roll rates at which tip-offs jump in two days of descent from 270 km [°/s: fraction]",
            "near the curves (19)–(21) (Fig. 5): 0.39–0.44 °/s for (19), 1.17–1.33 for (21), 1.58–1.79 for (20)",
            lambda s: {
                f"{e['roll_rate_deg_s']:g}": round(e["jump_fraction"], 3)
                for e in s["cases"][0]["roll_rates"]
                if e["jump_fraction"]
            },
            "The (19) band is met, and widened down to 0.36 °/s: the transverse tip-off moves λ off ω_x. At "
            "the (20) and (21) crossings no realisation jumps in two days: unexplained (the paper's (18) "
            "selects those relations for direct precession, G > R, only; which precession holds there is not "
            "checked). At 0.2 °/s 6 % jump, far from every curve: in the realisations followed, ω/λ ≈ 1.67 "
            "before the jump, i.e. 3ω = 5λ, a relation of (17) that (18) does not select.",
        ),
    ],
    "fig6-7-design-nomograms": [
        Difference(
            "d of bound (22) at 380 km, σ = 0.05 °/s, α* = 20°, p* = 0.95 [m/kg]",
            0.13,
            lambda s: next(
                c["d_required_m_per_kg"]
                for c in s["cases"]
                if c["altitude_km"] == 380 and c["sigma_deg_s"] == 0.05 and c["alpha_star_deg"] == 20
            ),
            "d ∝ σ²/(c0 q). With c0 = 2 instead of our 2.2 it is 0.126, which rounds to the paper's 0.13; a "
            "density 12 % below GOST 4401-81's at 380 km would do the same. The paper states neither: likely "
            "c0 = 2, not confirmed.",
        ),
    ],
    "moment-characteristic": [
        Difference(
            "largest error of |sin φ| + |cos φ| ≈ 1 + |sin 2φ|/(1 + √2)",
            0.015,
            lambda s: s["approx_max_error"],
            "Ours is the absolute error (0.0178 at φ = 13.6°). The paper's is the relative one: its largest "
            "value is 0.0148, at φ = 12.2°, which rounds to 0.015.",
        ),
    ],
    "design-worked-example": [
        Difference(
            "d for P(α_max < 20°) ≥ 0.95 at 380 km, σ = 0.05 °/s [m/kg]",
            "0.13 from (22) (ours of (22): 0.114)",
            lambda s: _case(s, "α* = 20°")["d_m_per_kg"],
            "The spatial Monte Carlo optimum, verified by plain Monte Carlo; the design of (22) verifies at "
            "P ≈ 0.74. (22) takes the restoring moment as (4/π)·m0·k_s·sin α, which at small α overstates the "
            "restoring energy of moment (1) by 2.1× (α* = 20°); the spatial motion over an orbit adds the "
            "rest (docs/design.md).",
        ),
    ],
}


def differences(study_name: str, summary: dict) -> list[dict]:
    """The paper's numbers against this run's, for a gallery study (empty for any other name).

    A value that the summary does not hold (e.g. a study edited to other cases) is reported as
    ``null`` with the reason kept, rather than failing the run.
    """
    out = []
    for item in DIFFERENCES.get(study_name, []):
        try:
            ours = item.ours(summary)
        except (KeyError, StopIteration, TypeError, IndexError):
            ours = None
        out.append(dict(quantity=item.quantity, paper=item.paper, ours=ours, reason=item.reason))
    return out
