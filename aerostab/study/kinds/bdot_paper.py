"""The paper's B-dot table beside ours (``docs/models.md#magnetic-control``): its recommended cyclogram
(Δm, Δctr) and damping-time range per initial rate, for SamSat-QB50 with three flat coils of 0.5 m²
effective area (Belokonov, Timbai & Nikolaev 2018, the table of recommended cyclograms).

The paper does not state the dipole limit, the gain, the compute interval, the magnetometer's sample
rate nor its damping threshold; ours are in each study's YAML. They set the time scale: the
saturated dipole's torque against the tumble's angular momentum fixes how fast the rate falls, so
our times are to be read against the paper's as ratios, not as a check of the model.
"""

#: ω0 [°/s] → ((Δm, Δctr) [s], (shortest, longest) damping time [s]) of the paper's table.
PAPER_TABLE = {
    90.0: ((1.5, 1.0), (23000.0, 47000.0)),
    80.0: ((1.5, 1.0), (24000.0, 33000.0)),
    70.0: ((1.5, 1.0), (15000.0, 25000.0)),
    60.0: ((2.0, 1.5), (13000.0, 18000.0)),
    50.0: ((2.0, 2.0), (10000.0, 15000.0)),
    40.0: ((2.0, 3.0), (10000.0, 13500.0)),
    30.0: ((3.0, 4.0), (5000.0, 10000.0)),
    20.0: ((3.0, 4.0), (4000.0, 5000.0)),
    10.0: ((3.0, 4.0), (2000.0, 3000.0)),
}


def paper_range_s(entry) -> tuple[float, float]:
    """The paper's (shortest, longest) damping time [s] where ``entry`` runs the paper's recommended cyclogram
    at a rate of its table, else (NaN, NaN)."""
    row = PAPER_TABLE.get(entry["omega0_deg_s"])
    if row is None or (entry["dt_measure_s"], entry["dt_control_s"]) != row[0]:
        return (float("nan"), float("nan"))
    return row[1]


def _ours(entry) -> dict | None:
    if entry is None:
        return None
    quantiles = entry.get("damping_time_s_quantiles") or {}
    return dict(
        label=entry["label"],
        dt_measure_s=entry["dt_measure_s"],
        dt_control_s=entry["dt_control_s"],
        damping_time_s=entry["damping_time_s"],
        damping_time_s_q05=quantiles.get("0.05"),
        damping_time_s_q95=quantiles.get("0.95"),
        damped_fraction=entry.get("damped_fraction"),
        spun_up=entry["spun_up"],
    )


def paper_comparison(entries: list[dict], recommended: list[dict]) -> list[dict]:
    """Per initial rate of the paper's table that the study ran: the paper's cyclogram and range, ours at
    the paper's cyclogram (null when the study did not run it) and our recommended cyclogram.

    Empty when a (rate, Δm, Δctr) has several cases (other keys vary too, e.g. a sweep of the dipole
    limit): which of them stands for "ours" would be arbitrary.
    """
    keys = [(e["omega0_deg_s"], e["dt_measure_s"], e["dt_control_s"]) for e in entries]
    if len(set(keys)) != len(keys):
        return []
    best = {r["omega0_deg_s"]: r for r in recommended}
    rows = []
    for rate, ((measure, control), (low, high)) in sorted(PAPER_TABLE.items()):
        at_rate = [e for e in entries if e["omega0_deg_s"] == rate]
        if not at_rate:
            continue
        at_paper = next((e for e in at_rate if (e["dt_measure_s"], e["dt_control_s"]) == (measure, control)), None)
        chosen = best.get(rate)
        recommended_entry = next((e for e in at_rate if chosen and e["label"] == chosen["label"]), None)
        rows.append(
            dict(
                omega0_deg_s=rate,
                paper=dict(dt_measure_s=measure, dt_control_s=control, damping_time_s=[low, high]),
                ours_at_paper_cyclogram=_ours(at_paper),
                ours_recommended=_ours(recommended_entry),
            )
        )
    return rows


def _time(ours) -> str:
    if ours is None:
        return "not run"
    if ours["spun_up"]:
        return "spin-up"
    if ours["damping_time_s"] is None:
        return "not damped"
    text = f"{ours['damping_time_s']:.0f}"
    low, high = ours["damping_time_s_q05"], ours["damping_time_s_q95"]
    if low is not None and high is None:
        text += f" ({low:.0f}–beyond the horizon)"
    elif low is not None and high != low:
        text += f" ({low:.0f}–{high:.0f})"
    return text


def paper_comparison_markdown(rows: list[dict]) -> str:
    """The section of damping_table.md that puts the paper's table beside ours, row by row."""
    if not rows:
        return ""
    lines = [
        "",
        "## The paper's table beside ours",
        "",
        "The paper's recommended cyclogram and damping-time range per initial rate (SamSat-QB50, 0.5 m² coils), "
        "our damping time at that cyclogram and at our recommended one: median (5–95 %) over the realisations. "
        "The paper does not state its dipole limit, gain, compute interval, sample rate or threshold; ours are "
        "in the study file, and they set the time scale.",
        "",
        "| ω0 [°/s] | paper (Δm, Δctr) | paper [s] | ours at the paper's cyclogram [s] | our recommended (Δm, Δctr) "
        "| ours there [s] |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        paper, recommended = row["paper"], row["ours_recommended"]
        choice = (
            "none" if recommended is None else f"{recommended['dt_measure_s']:g} s, {recommended['dt_control_s']:g} s"
        )
        lines.append(
            f"| {row['omega0_deg_s']:g} | {paper['dt_measure_s']:g} s, {paper['dt_control_s']:g} s | "
            f"{paper['damping_time_s'][0]:.0f}–{paper['damping_time_s'][1]:.0f} | "
            f"{_time(row['ours_at_paper_cyclogram'])} | {choice} | {_time(recommended)} |"
        )
    return "\n".join(lines) + "\n"
