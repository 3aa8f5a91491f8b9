"""What the figures call things: names for code names, a case's resolved values, horizons in orbits.

The figures read the saved ``study.yaml`` of a results folder; these helpers turn its code names
(``gost4401-81``, ``samsat-qb50``) into the names a reader knows, resolve one case's value of a
dotted key (the first case's sections, patched by the case's entry under ``cases``) and give a
horizon in orbits of the study's circular orbit. No JAX, no simulation.
"""

import math
import re

from aerostab.constants import EARTH_MU_M3_S2, EARTH_RADIUS_M

#: Presets → the satellites' names.
SPACECRAFT_NAMES = {"samsat-qb50": "SamSat-QB50", "samsat-218d": "SamSat-218D"}

#: Atmosphere tables → the standards' names (docs/models.md#orbit-and-atmosphere).
ATMOSPHERE_NAMES = {"gost4401-81": "GOST 4401-81", "us1976": "US 1976"}

#: α_max at or above which a motion counts as tumbling where the study gives no threshold of its own
#: (the ``alpha_max_cdf`` kind's default; docs/models.md#monte-carlo-conventions).
TUMBLING_THRESHOLD_DEG = 175.0


def spacecraft_name(study: dict, default: str = "the study's spacecraft") -> str:
    """``SamSat-QB50`` for the preset ``samsat-qb50``; ``default`` for a spacecraft without a preset."""
    preset = (study.get("spacecraft") or {}).get("preset")
    return SPACECRAFT_NAMES.get(preset, preset) if preset else default


def atmosphere_name(study: dict) -> str:
    """``GOST 4401-81``, ``US 1976``, or ``exponential atmosphere`` (a mapping: the exponential model)."""
    atmosphere = (study.get("environment") or {}).get("atmosphere")
    if isinstance(atmosphere, str):
        return ATMOSPHERE_NAMES.get(atmosphere, atmosphere)
    return "exponential atmosphere"


def case_entry(study: dict, label: str) -> dict:
    """The entry of ``cases`` with this label (what differs from the first case), ``{}`` if none."""
    for entry in study.get("cases") or []:
        if isinstance(entry, dict) and entry.get("label") == label:
            return entry
    return {}


def case_value(study: dict, label: str | None, dotted_key: str, default=None):
    """The value of ``dotted_key`` (``simulation.horizon_s``) in the case ``label``: its entry, else the sections."""
    for source in (case_entry(study, label) if label is not None else {}, study):
        node = source
        for part in dotted_key.split("."):
            if not isinstance(node, dict) or part not in node:
                break
            node = node[part]
        else:
            return node
    return default


def orbital_period_s(study: dict, label: str | None = None) -> float:
    """Period [s] of the (circular) orbit of a case: 2π √(a³/μ), a = R_E + H; NaN without an altitude."""
    altitude_km = case_value(study, label, "orbit.altitude_km")
    if altitude_km is None:
        return math.nan
    mu = case_value(study, label, "orbit.mu_m3_s2", EARTH_MU_M3_S2)
    radius_m = 1e3 * case_value(study, label, "orbit.earth_radius_km", EARTH_RADIUS_M / 1e3)
    return 2.0 * math.pi * math.sqrt((radius_m + 1e3 * float(altitude_km)) ** 3 / mu)


def orbits_text(seconds: float, period_s: float) -> str:
    """A time in orbits: ``0.25 orbit``, ``≈ 3 orbits`` (within 3 % of a quarter orbit), ``1.7 orbits``."""
    if not (math.isfinite(seconds) and math.isfinite(period_s) and period_s > 0):
        return f"{seconds:g} s"
    orbits = seconds / period_s
    quarter = round(4.0 * orbits) / 4.0
    if quarter > 0 and abs(orbits - quarter) <= 0.03 * quarter:
        prefix = "" if abs(orbits - quarter) <= 1e-3 * quarter else "≈ "
        value = quarter
    else:
        prefix, value = "", float(f"{orbits:.2g}")
    return f"{prefix}{value:g} orbit" + ("s" if value > 1 else "")


def horizon_text(seconds: float, period_s: float) -> str:
    """``≈ 0.25 orbit (1350 s)``: the horizon in orbits, then in seconds."""
    return f"{orbits_text(seconds, period_s)} ({seconds:g} s)"


_HORIZON_PART = re.compile(r"\bhorizon = ([0-9.e+]+) s\b")


def readable_label(study: dict, label: str) -> str:
    """A case label for a legend: a sweep's ``horizon = 1350 s`` becomes ``horizon ≈ 0.25 orbit (1350 s)``;
    the one case of a study without cases (labelled with the study's name) becomes ``""``."""
    if label == study.get("name") and not study.get("cases"):
        return ""
    period = orbital_period_s(study, label)
    return _HORIZON_PART.sub(lambda match: f"horizon {horizon_text(float(match.group(1)), period)}", label)


def rates_text(study: dict, label: str | None = None) -> str:
    """The tip-off of a case in the paper's symbols: ``3σ_ω = (0.5, 2.5, 2.5) °/s``, ``σ = 0.05 °/s``, …"""
    rates = case_value(study, label, "initial.rates") or {}
    law = rates.get("law")

    def vector(key):
        values = rates.get(key) or {}
        return "(" + ", ".join(f"{values.get(axis, 0):g}" for axis in "xyz") + ")"

    if law == "normal":
        return f"3σ_ω = {vector('three_sigma_deg_s')} °/s (x, y, z)"
    if law == "fixed":
        return f"ω0 = {vector('deg_s')} °/s (x, y, z)"
    if law == "rayleigh":
        return f"Rayleigh σ = {rates.get('sigma_deg_s', float('nan')):g} °/s"
    if law == "uniform":
        return f"uniform |α̇0| ≤ {rates.get('max_deg_s', float('nan')):g} °/s"
    if law == "tumbling":
        direction = "random directions" if rates.get("direction") == "random" else "about a fixed axis"
        return f"|ω0| = {rates.get('magnitude_deg_s', float('nan')):g} °/s, {direction}"
    return ""
