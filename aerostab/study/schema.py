"""The typed study schema: every option declared once, with type, unit, default, range, description.

A study file (docs/study-reference.md) is a mapping of sections (their building blocks,
:func:`option`, :class:`Section`, the grids, are :mod:`aerostab.study.schema_fields`). Each section
is a pydantic model that forbids unknown keys and validates strictly (``"330"`` is not a number,
``1`` is not ``true``). Units are part of the key names (``altitude_km``, ``alpha0_deg``,
``three_sigma_deg_s``); :func:`unit_of_key` reads them back for the reference document, which
:mod:`aerostab.study.reference` generates from these declarations — nothing about an option is
written twice.

Ranges are pydantic constraints (``ge``/``gt``/``le``/``lt``); checks that involve several sections
(the altitude against the chosen atmosphere table, the spacecraft's physical sense, what a study
kind accepts) are in :func:`aerostab.study.cross_checks.semantic_issues` and the kinds' own checks,
so that every problem of a file is reported at once, each as ``dotted.key: what is wrong, got
VALUE``.

Study kinds add their own sections (:class:`aerostab.study.kinds.StudyKind`): the model of a study
of kind ``K`` is :class:`StudyBase` plus the sections that ``K`` declares.
"""

import re
from typing import Annotated, Literal, Union

from pydantic import (
    Discriminator,
    Field,
    Tag,
    field_validator,
)

from aerostab.constants import EARTH_MU_M3_S2, EARTH_RADIUS_M
from aerostab.study.schema_fields import (  # noqa: F401 - re-exported: the schema's building blocks
    CUSTOM_ERROR,
    EPOCH_RANGE_TEXT,
    Epoch,
    GridRange,
    Inertia,
    Length3,
    MagneticFieldName,
    PresetName,
    RangeTriple,
    RatesFrame,
    Section,
    TableName,
    TorqueName,
    ValuesOrRange,
    custom_error,
    epoch_decimal_year,
    grid_count,
    grid_size,
    grid_values,
    option,
    unit_of_key,
)


class SpacecraftSection(Section):
    """The spacecraft box (docs/models.md#spacecraft-and-frames): a preset, any of whose values a key overrides."""

    preset: PresetName | None = option(
        None,
        description="Spacecraft of the paper (see `aerostab list`); the other keys override its values. "
        "Without a preset, size_m, mass_kg, inertia_kg_m2 and cp_offset_m are required.",
        default_text="none",
    )
    size_m: Length3 | None = option(
        None,
        description="Box sides [l, b, b]: length along the long body axis x, then the base.",
        type_text="[l, b, b]",
        range_text="> 0 each",
        default_text="preset's",
    )
    mass_kg: float | None = option(
        None,
        ge=0.01,
        le=1e5,
        description="Mass (enters the orbit decay only). Range: a 10 g chip-satellite to a 100 t station.",
        default_text="preset's",
    )
    inertia_kg_m2: Inertia | None = option(
        None,
        description="Inertia about the CM in body axes: [Jx, Jy, Jz] or a full 3x3 matrix. "
        "Checked for symmetry, positive principal moments and the triangle inequalities.",
        type_text="[Jx, Jy, Jz] or 3x3",
        range_text="principal moments > 0, J1 + J2 >= J3",
        default_text="preset's",
    )
    cp_offset_m: float | None = option(
        None,
        description="Static stability margin Δx: CM → centre of pressure, CP behind the CM (> 0 is stable).",
        range_text="|Δx| <= l/2",
        default_text="preset's",
    )
    drag_coefficient: float | None = option(
        None,
        ge=0.5,
        le=5,
        description="Free-molecular drag coefficient c0 (2.2: totally inelastic impact; free-molecular values lie "
        "between about 2 and 4).",
        default_text="preset's (2.2)",
    )


class OrbitSection(Section):
    """The circular orbit (docs/models.md#orbit-and-atmosphere)."""

    altitude_km: float = option(
        ge=100,
        le=1200,
        description="Initial altitude H of the circular orbit; must also lie inside the atmosphere table.",
    )
    inclination_deg: float = option(51.6, ge=0, le=180, description="Inclination (51.6°: ISS deployment).")
    raan_deg: float = option(0.0, ge=-360, le=360, description="Right ascension of the ascending node.")
    decay: bool = option(False, description="Let the altitude decay by drag while the attitude evolves.")
    mu_m3_s2: float = option(
        EARTH_MU_M3_S2,
        ge=3.94e14,
        le=4.03e14,
        description="Earth's gravitational parameter μ, within about 1 % of 3.986e14 (the atmosphere and field "
        "models are the Earth's).",
    )
    earth_radius_km: float = option(
        EARTH_RADIUS_M / 1e3,
        ge=6350,
        le=6400,
        description="Earth's radius R_E (6371 km: the paper's mean radius; polar 6356.8, equatorial 6378.1 km).",
    )
    epoch: Epoch = option(
        "2026-01-01",
        description="UTC date (or date and time, or decimal year) of t = 0: the Earth's rotation angle and the "
        "IGRF coefficients of the geomagnetic field (environment.magnetic_field) are taken at this epoch.",
        type_text="date or decimal year",
        range_text=EPOCH_RANGE_TEXT,
        default_text="`2026-01-01`",
    )


class Axes(Section):
    """A vector given per body axis."""

    x: float = option(0.0, description="Component along body x (the long axis; roll).")
    y: float = option(0.0, description="Component along body y.")
    z: float = option(0.0, description="Component along body z.")


class BiasAxes(Axes):
    """A magnetometer bias per body axis [nT]."""

    x: float = option(0.0, ge=-1e7, le=1e7, description="Component along body x (the long axis).")
    y: float = option(0.0, ge=-1e7, le=1e7, description="Component along body y.")
    z: float = option(0.0, ge=-1e7, le=1e7, description="Component along body z.")


class ResidualDipoleAxes(Axes):
    """The residual dipole per body axis [A·m²]."""

    x: float = option(0.0, ge=-10, le=10, description="Component along body x (the long axis).")
    y: float = option(0.0, ge=-10, le=10, description="Component along body y.")
    z: float = option(0.0, ge=-10, le=10, description="Component along body z.")


class DirectionAxes(Axes):
    """A direction in body axes (normalised; need not be a unit vector, but at least 1e-6 long)."""

    x: float = option(0.0, ge=-1e6, le=1e6, description="Component along body x (the long axis; roll).")
    y: float = option(0.0, ge=-1e6, le=1e6, description="Component along body y.")
    z: float = option(1.0, ge=-1e6, le=1e6, description="Component along body z.")


class ExponentialAtmosphereSection(Section):
    """``ρ = ρ0·exp(−(H − H0)/H_s)`` (docs/models.md#orbit-and-atmosphere), valid from 100 to 2000 km."""

    model: Literal["exponential"] = option(description="Selects the exponential model.")
    rho0_kg_m3: float = option(
        gt=0, le=1.3, description="Density ρ0 at the reference altitude H0 (at most sea level's 1.225 kg/m³)."
    )
    h0_km: float = option(ge=0, le=2000, description="Reference altitude H0.")
    scale_height_km: float = option(
        ge=1, le=1000, description="Density scale height H_s (about 6-100 km from 100 to 1000 km altitude)."
    )


def _atmosphere_tag(value):
    if isinstance(value, str):
        return "table"
    if isinstance(value, dict | ExponentialAtmosphereSection):
        return "mapping"
    return None


Atmosphere = Annotated[
    Union[Annotated[TableName, Tag("table")], Annotated[ExponentialAtmosphereSection, Tag("mapping")]],  # noqa: UP007
    Discriminator(
        _atmosphere_tag,
        custom_error_type=CUSTOM_ERROR,
        custom_error_message="must be a table name ('gost4401-81', 'us1976') or a mapping {model: exponential, ...}",
    ),
]


class EnvironmentSection(Section):
    """Atmosphere, co-rotation, geomagnetic field, torques (docs/models.md#orbit-and-atmosphere, #torques)."""

    atmosphere: Atmosphere = option(
        "gost4401-81",
        description="Density model: a table (`gost4401-81`, the paper's standard; `us1976`) or "
        "{model: exponential, rho0_kg_m3, h0_km, scale_height_km}. Altitudes outside it are errors.",
        type_text="table name or mapping",
        range_text="`gost4401-81` (80-1200 km), `us1976` (86-1000 km), exponential (100-2000 km)",
    )
    corotation: bool = option(
        True, description="The atmosphere co-rotates with the Earth (the default; the paper's analysis ignores it)."
    )
    torques: list[TorqueName] = option(
        default_factory=lambda: ["aerodynamic", "gravity_gradient"],
        description="Torques that act, by name; an empty list gives torque-free motion. `hysteresis_rods`: the "
        "rods of the `rods` section (kinds bdot, hysteresis); `residual_dipole`: the constant dipole "
        "`residual_dipole_A_m2`. Both need a magnetic field; the B-dot coils are set in `control`, not here.",
    )
    magnetic_field: MagneticFieldName = option(
        "none",
        description="Geomagnetic field: `none`, `dipole` (the tilted dipole of IGRF's degree-1 terms at orbit.epoch) "
        "or `igrf` (IGRF-14 to degree 13), turning with the Earth under the orbit. The magnetic kinds "
        "(bdot, hysteresis) and the magnetic torques need one.",
    )
    residual_dipole_A_m2: ResidualDipoleAxes = option(
        default_factory=ResidualDipoleAxes,
        description="Residual magnetic dipole of the spacecraft in body axes (typical CubeSats: 1e-3 to 1e-2 A·m² "
        "per axis); acts when `residual_dipole` is in `torques`.",
    )

    @field_validator("torques")
    @classmethod
    def _no_repeats(cls, torques):
        if len(set(torques)) != len(torques):
            raise custom_error("must not name a torque twice")
        return torques


#: Largest body rate [°/s] a study may give (2.8 turns per second, beyond any tip-off or tumble after
#: separation: deployers give a few °/s, a failed separation some 100 °/s).
MAX_RATE_DEG_S = 1000.0


class SigmaAxes(Section):
    """Per-axis 3σ of the normal law; defaults: the deployer of the paper's Fig. 3."""

    x: float = option(0.5, ge=0, le=MAX_RATE_DEG_S, description="3σ about body x (roll).")
    y: float = option(2.5, ge=0, le=MAX_RATE_DEG_S, description="3σ about body y.")
    z: float = option(2.5, ge=0, le=MAX_RATE_DEG_S, description="3σ about body z.")


class RateAxes(Section):
    """Body rates per axis [°/s]."""

    x: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Rate about body x (roll).")
    y: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Rate about body y.")
    z: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Rate about body z.")


_FRAME_DESCRIPTION = "Rates relative to the orbital frame (default) or to inertial space."


class NormalRates(Section):
    """Independent normal rates per body axis, zero mean, given 3σ."""

    law: Literal["normal"] = option(description="Per-axis normal law.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    three_sigma_deg_s: SigmaAxes = option(default_factory=SigmaAxes, description="3σ per body axis.")


class RayleighRates(Section):
    """Transverse rate of Rayleigh-distributed magnitude, uniformly random direction; fixed roll."""

    law: Literal["rayleigh"] = option(description="Rayleigh transverse magnitude, random direction.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    sigma_deg_s: float = option(
        ge=0, le=MAX_RATE_DEG_S, description="Rayleigh scale σ of the transverse rate magnitude."
    )
    roll_deg_s: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Fixed roll rate ω_x.")


class UniformRates(Section):
    """Transverse rate of magnitude uniform on [0, max], uniformly random direction; fixed roll."""

    law: Literal["uniform"] = option(description="Uniform transverse magnitude, random direction.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    max_deg_s: float = option(ge=0, le=MAX_RATE_DEG_S, description="Upper bound of the transverse rate magnitude.")
    roll_deg_s: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Fixed roll rate ω_x.")


class FixedRates(Section):
    """Given rates (one realisation)."""

    law: Literal["fixed"] = option(description="Given values.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    deg_s: RateAxes = option(default_factory=RateAxes, description="Body rates per axis.")


class TumblingRates(Section):
    """Rates of given magnitude |ω0| about a fixed body axis or a uniformly random one (tumbling after separation)."""

    law: Literal["tumbling"] = option(description="Given magnitude, fixed or random direction.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    magnitude_deg_s: float = option(
        ge=0, le=MAX_RATE_DEG_S, description="|ω0|, the magnitude of the initial body rates."
    )
    direction: Literal["fixed", "random"] = option(
        "fixed",
        description="`fixed`: along `axis`; `random`: uniform on the unit sphere, drawn per realisation "
        "(stream `tip_off`).",
    )
    axis: DirectionAxes = option(
        default_factory=DirectionAxes,
        description="Direction of ω0 in body axes when `direction` is fixed (normalised; default body z, a "
        "transverse tumble).",
    )


Rates = Annotated[
    Union[NormalRates, RayleighRates, UniformRates, FixedRates, TumblingRates],  # noqa: UP007
    Field(discriminator="law"),
]
RATE_LAWS = {
    "normal": NormalRates,
    "rayleigh": RayleighRates,
    "uniform": UniformRates,
    "fixed": FixedRates,
    "tumbling": TumblingRates,
}


class InitialSection(Section):
    """Initial attitude and tip-off rates (docs/models.md#monte-carlo-conventions)."""

    alpha0_deg: float = option(
        0.0, ge=0, le=180, description="Initial angle of attack α0 (tilt of body x from the flow)."
    )
    plane_angle_deg: float = option(
        0.0,
        ge=-360,
        le=360,
        description="Roll of the α0 plane about the flow (0: α0 lies in the orbit plane).",
    )
    rates: Rates = option(
        default_factory=lambda: FixedRates(law="fixed"),
        description="Initial body rates: a mapping with `law` = normal | rayleigh | uniform | fixed | tumbling "
        "(tables below).",
        type_text="mapping",
        default_text="`{law: fixed, deg_s: {x: 0, y: 0, z: 0}}`",
    )


#: Longest simulated time [s]: a Julian year (orbits of these satellites decay within weeks to years).
MAX_HORIZON_S = 365.25 * 86400.0


class SimulationSection(Section):
    """Integration settings (see docs/integrator.md)."""

    horizon_s: float = option(
        5400.0, gt=0, le=MAX_HORIZON_S, description="Simulated time (5400 s: about one orbit; at most a year)."
    )
    method: Literal["rk4", "tsit5"] = option(
        "rk4",
        description=(
            "Runge–Kutta tableau: `rk4` (classic, order 4; the faster for α_max errors of about 1e-2°) "
            "or `tsit5` (Tsitouras 5(4), order 5, second-order crossing prediction; the faster at 1e-4° "
            "and below, e.g. h = 12 s for 1e-4°)."
        ),
    )
    step_s: float = option(
        0.5, ge=1e-4, le=600, description="Nominal step h; steps are shortened to land on face crossings."
    )
    output_step_s: float = option(
        1.0,
        ge=1e-3,
        description="Spacing of the tabulated output; α_max is the maximum over the motion itself, not over this grid.",
    )
    locate_face_crossings: bool = option(
        True, description="Land steps on face crossings (keeps the method's order); false steps across the kinks."
    )


#: Most realisations per case (10⁹: the samples alone then take some 40 GB).
MAX_REALISATIONS = 10**9
#: Largest seed: jax.random.key takes a signed 64-bit integer.
MAX_SEED = 2**63 - 1
#: Most realisations in one vmapped chunk (2²⁰: some hundred MB of states per chunk).
MAX_CHUNK_SIZE = 2**20


class MonteCarloSection(Section):
    """Ensemble settings (used by the Monte Carlo kinds)."""

    realisations: int = option(1000, ge=1, le=MAX_REALISATIONS, description="Number of realisations per case.")
    seed: int = option(
        1, ge=0, le=MAX_SEED, description="Seed of the study's random streams (jax.random.key(seed), a 64-bit integer)."
    )
    chunk_size: int | None = option(
        None,
        ge=1,
        le=MAX_CHUNK_SIZE,
        description="Realisations per vmapped chunk (and per checkpoint); results do not depend on it.",
        default_text="chosen from a memory budget",
    )


_NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


class StudyHeader(Section):
    """The top-level keys of every study: ``name``, ``kind``, ``description``."""

    name: str = option(
        description="Study name; also the default results folder results/<name>/.",
        range_text="letters, digits, `.`, `_`, `-`",
    )
    kind: str = option(description="Study kind (see `aerostab list`).", range_text="a registered kind")
    description: str = option("", description="Free text, copied into the results.")
    confirm_large_run: bool = option(
        False,
        description="Run a study whose estimated work, table rows or memory exceed the limits that otherwise refuse "
        "it before it starts (docs/study-reference.md, 'Limits'); a study beyond this machine's memory is refused "
        "regardless.",
    )

    @field_validator("name")
    @classmethod
    def _file_name_safe(cls, name):
        if not _NAME_PATTERN.match(name):
            raise custom_error(
                "must be usable as a folder name (letters, digits, '.', '_', '-', not starting with '.')"
            )
        return name


class StudyBase(StudyHeader):
    """Top-level keys and the sections that the study kinds share (docs/study-reference.md).

    A kind takes all of them (``trajectory``) or a subset (:attr:`StudyKind.common_sections`).
    """

    spacecraft: SpacecraftSection = option(description="The spacecraft.", type_text="mapping")
    orbit: OrbitSection = option(description="The orbit.", type_text="mapping")
    environment: EnvironmentSection = option(
        default_factory=EnvironmentSection, description="Atmosphere and torques.", type_text="mapping"
    )
    initial: InitialSection = option(
        default_factory=InitialSection, description="Initial conditions.", type_text="mapping"
    )
    simulation: SimulationSection = option(
        default_factory=SimulationSection, description="Integration settings.", type_text="mapping"
    )
    montecarlo: MonteCarloSection = option(
        default_factory=MonteCarloSection, description="Monte Carlo settings.", type_text="mapping"
    )


#: Section name → model, for the sections that every kind has (in file order).
COMMON_SECTIONS = {
    "spacecraft": SpacecraftSection,
    "orbit": OrbitSection,
    "environment": EnvironmentSection,
    "initial": InitialSection,
    "simulation": SimulationSection,
    "montecarlo": MonteCarloSection,
}

#: Top-level keys handled before validation (expanded into cases).
CASE_KEYS = ("cases", "sweep")
