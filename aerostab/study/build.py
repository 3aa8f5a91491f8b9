"""Physics objects from validated study sections (degrees, km, nT → SI here, nowhere else).

Shared by every study kind: the spacecraft, the environment (with its geomagnetic field), the
torques, the attitude model and the initial state of one case; for the magnetic kinds also
the hysteresis rods, the B-dot controller, its cyclogram and the magnetometer.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from aerostab.control import MIN_DELAY_S, BdotController, Cyclogram, Magnetometer
from aerostab.dynamics import AttitudeModel, initial_state
from aerostab.environment import CircularOrbit, Environment, ExponentialAtmosphere, load_table_atmosphere
from aerostab.environment.geomagnetic import magnetic_field_from_name
from aerostab.montecarlo import (
    AbstractRateDispersion,
    AngleDispersion,
    FixedRates,
    MagnitudeRates,
    NormalRates,
    RayleighRates,
    TipOff,
    UniformRates,
)
from aerostab.simulate import Integrator
from aerostab.spacecraft import Spacecraft
from aerostab.torques import TORQUES, HysteresisTorque, ResidualDipoleTorque
from aerostab.torques.hysteresis import ROD_LOOPS, FlatleyHenrettyRod, HysteresisRod, HysteresisRods

#: Body axis name → unit vector.
BODY_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def build_atmosphere(atmosphere):
    """A table name or an :class:`ExponentialAtmosphereSection` → an atmosphere model."""
    if isinstance(atmosphere, str):
        return load_table_atmosphere(atmosphere)
    return ExponentialAtmosphere(
        jnp.asarray(atmosphere.rho0_kg_m3, dtype=float),
        jnp.asarray(atmosphere.h0_km * 1e3, dtype=float),
        jnp.asarray(atmosphere.scale_height_km * 1e3, dtype=float),
    )


def build_spacecraft(section) -> Spacecraft:
    """Spacecraft of a resolved ``spacecraft`` section: every value filled in and checked by the loader
    (:func:`aerostab.study.cross_checks.resolve_spacecraft`), so it is only constructed here."""
    values = (section.size_m, section.mass_kg, section.inertia_kg_m2, section.cp_offset_m, section.drag_coefficient)
    if any(value is None for value in values):
        raise ValueError("spacecraft section not resolved (a value is missing): load the study with load_study")
    return Spacecraft(*values)


def box_parameters(section) -> dict:
    """Plain numbers (numpy, SI) of a resolved ``spacecraft`` section, for the closed-form kinds.

    Keys: ``size_m`` (3,), ``length_m`` l, ``width_m`` b (= b_y), ``mass_kg``, ``inertia_kg_m2``
    (3, 3), ``inertia_x_kg_m2`` J_x, ``transverse_inertia_kg_m2`` J_n (mean of J_y and J_z, as
    :attr:`Spacecraft.transverse_inertia_kg_m2`), ``cp_offset_m`` Δx, ``drag_coefficient`` c0,
    ``reference_area_m2`` S = b_y b_z, ``side_ratio`` k_s = l/b_y, ``relative_margin`` Δx/l,
    ``design_parameter_m_per_kg`` d = Δx l b/J_n. (No JAX: evaluating the
    :class:`Spacecraft` properties eagerly would compile every small operation.)
    """
    size = np.asarray(section.size_m, dtype=float)
    inertia = np.asarray(section.inertia_kg_m2, dtype=float)
    inertia = np.diag(inertia) if inertia.shape == (3,) else inertia
    transverse = 0.5 * (inertia[1, 1] + inertia[2, 2])
    cp_offset = float(section.cp_offset_m)
    return dict(
        size_m=size,
        length_m=float(size[0]),
        width_m=float(size[1]),
        mass_kg=float(section.mass_kg),
        inertia_kg_m2=inertia,
        inertia_x_kg_m2=float(inertia[0, 0]),
        transverse_inertia_kg_m2=float(transverse),
        cp_offset_m=cp_offset,
        drag_coefficient=float(section.drag_coefficient),
        reference_area_m2=float(size[1] * size[2]),
        side_ratio=float(size[0] / size[1]),
        relative_margin=cp_offset / float(size[0]),
        design_parameter_m_per_kg=cp_offset * float(size[0] * size[1]) / float(transverse),
    )


def build_magnetic_field(orbit, environment):
    """The geomagnetic field of ``environment.magnetic_field`` at ``orbit.epoch`` (None for ``none``)."""
    name = getattr(environment, "magnetic_field", "none")
    if name == "none":
        return None
    return magnetic_field_from_name(name, orbit.epoch)


def build_environment(orbit, environment) -> Environment:
    """Environment (circular orbit, atmosphere, geomagnetic field) of the ``orbit`` and ``environment`` sections."""
    circular = CircularOrbit(
        orbit.altitude_km * 1e3,
        np.deg2rad(orbit.inclination_deg),
        np.deg2rad(orbit.raan_deg),
        decay=orbit.decay,
        corotation=environment.corotation,
        mu_m3_s2=orbit.mu_m3_s2,
        earth_radius_m=orbit.earth_radius_km * 1e3,
    )
    field = build_magnetic_field(orbit, environment)
    if field is None:
        return Environment(circular, build_atmosphere(environment.atmosphere))
    return Environment(circular, build_atmosphere(environment.atmosphere), magnetic_field=field)


def build_rods(rods):
    """:class:`aerostab.torques.HysteresisRods` of a ``rods`` section (kinds bdot, hysteresis).

    One rod of the section's loop model and material (loop parameters overridden by the keys
    that are given) along each of ``rods.axes``, ``rods.per_axis`` identical rods on each.
    """
    loop = ROD_LOOPS[rods.material]
    loop = loop._replace(
        **{
            key: getattr(rods, key)
            for key in ("coercive_force_A_m", "remanence_T", "saturation_T")
            if getattr(rods, key) is not None
        }
    )
    first_axis = BODY_AXES[rods.axes[0]]
    if rods.loop_model == "parallelogram":
        rod = HysteresisRod.from_loop(
            loop,
            first_axis,
            volume_m3=rods.volume_m3,
            relative_permeability=rods.relative_permeability,
            **({} if rods.saturate else {"saturation_T": None}),
        )
    else:
        rod = FlatleyHenrettyRod.from_loop(
            loop, first_axis, volume_m3=rods.volume_m3, demagnetising_factor=rods.demagnetising_factor
        )
    return HysteresisRods.along_axes(rod, [BODY_AXES[axis] for axis in rods.axes], rods_per_axis=rods.per_axis)


def build_controller(control):
    """:class:`aerostab.control.BdotController` of a ``control`` section; None for ``mode: none``."""
    if control.mode == "none":
        return None
    bdot = control.bdot
    return BdotController(
        bdot.gain, coil_area_m2=bdot.coil_area_m2, current_limit_A=bdot.max_current_A, saturation=bdot.saturation
    )


def build_cyclogram(control, magnetometer):
    """:class:`aerostab.control.Cyclogram` of ``control.bdot``, sampled every ``magnetometer.sample_interval_s``."""
    bdot = control.bdot
    return Cyclogram(
        bdot.dt_measure_s,
        bdot.dt_compute_s,
        bdot.dt_control_s,
        bdot.dt_delay_s,
        sample_interval_s=magnetometer.sample_interval_s,
    )


def build_record_cyclogram(record_interval_s, sample_interval_s):
    """The cyclogram of a run without coils (``control.mode: none``): only its period matters.

    :func:`aerostab.detumbling.simulate_detumbling` records once per cycle and steps each phase on
    its own grid; without a controller nothing is measured or held, so the cycle is made of a
    minimal measurement (3 samples), compute (one sample interval) and delay (0.25 s) and a long
    "control" phase stepped at ``simulation.max_step_s``: period ``record_interval_s``.
    """
    h = float(sample_interval_s)
    return Cyclogram(2 * h, h, float(record_interval_s) - 3 * h - MIN_DELAY_S, MIN_DELAY_S, sample_interval_s=h)


def build_magnetometer(magnetometer):
    """:class:`aerostab.control.Magnetometer` of a ``magnetometer`` section (nT, μT → T)."""
    bias = magnetometer.bias_nT
    return Magnetometer(
        range_T=magnetometer.range_uT * 1e-6,
        resolution_T=magnetometer.resolution_nT * 1e-9,
        noise_std_T=magnetometer.noise_std_nT * 1e-9,
        bias_T=np.array([bias.x, bias.y, bias.z], dtype=float) * 1e-9,
        coil_coupling_T_per_A_m2=magnetometer.coil_coupling_T_per_A_m2,
        coil_decay_time_s=magnetometer.coil_decay_time_s,
        sample_interval_s=float(magnetometer.sample_interval_s),
    )


def build_torques(study) -> tuple:
    """The torques named in ``environment.torques``: parameter-free ones by name, the magnetic ones
    (:data:`aerostab.torques.names.MAGNETIC_TORQUE_NAMES`) from their sections."""
    torques = []
    for name in study.environment.torques:
        if name == "hysteresis_rods":
            torques.append(HysteresisTorque(build_rods(study.rods)))
        elif name == "residual_dipole":
            dipole = study.environment.residual_dipole_A_m2
            torques.append(ResidualDipoleTorque(np.array([dipole.x, dipole.y, dipole.z], dtype=float)))
        else:
            torques.append(TORQUES[name]())
    return tuple(torques)


def build_model(study) -> AttitudeModel:
    """Spacecraft + environment + the named torques of one (resolved) study case."""
    return AttitudeModel(
        build_spacecraft(study.spacecraft), build_environment(study.orbit, study.environment), build_torques(study)
    )


def build_integrator(simulation) -> Integrator:
    """The integrator of a ``simulation:`` section (method, step, crossing location)."""
    return Integrator(
        step_s=float(simulation.step_s),
        locate_face_crossings=simulation.locate_face_crossings,
        method=simulation.method,
    )


def rate_dispersion(rates) -> AbstractRateDispersion:
    """The tip-off law of an ``initial.rates`` mapping (any ``law``), in SI."""
    frame = rates.frame
    if rates.law == "normal":
        s = rates.three_sigma_deg_s
        return NormalRates(np.deg2rad([s.x, s.y, s.z]), frame=frame)
    if rates.law == "rayleigh":
        return RayleighRates(np.deg2rad(rates.sigma_deg_s), np.deg2rad(rates.roll_deg_s), frame=frame)
    if rates.law == "uniform":
        return UniformRates(np.deg2rad(rates.max_deg_s), np.deg2rad(rates.roll_deg_s), frame=frame)
    if rates.law == "tumbling":
        axis = rates.axis
        return MagnitudeRates(
            jnp.asarray(np.deg2rad(rates.magnitude_deg_s)),
            jnp.asarray([axis.x, axis.y, axis.z], dtype=float),
            random=rates.direction == "random",
            frame=frame,
        )
    d = rates.deg_s
    return FixedRates(np.deg2rad([d.x, d.y, d.z]), frame=frame)


def build_tip_off(initial) -> TipOff:
    """Tip-off (rates law, α0 in the fixed plane ``initial.plane_angle_deg``) of an ``initial`` section."""
    angle = AngleDispersion(np.deg2rad(initial.alpha0_deg), "fixed", np.deg2rad(initial.plane_angle_deg))
    return TipOff(rate_dispersion(initial.rates), angle)


def initial_state_vector(model: AttitudeModel, initial, rates_deg_s) -> jnp.ndarray:
    """State vector at t = 0 from the ``initial`` section and body rates [°/s] (x, y, z)."""
    return initial_state(
        model,
        jnp.asarray(np.deg2rad(initial.alpha0_deg)),
        jnp.asarray(np.deg2rad(np.asarray(rates_deg_s, dtype=float))),
        rates_frame=initial.rates.frame,
        plane_angle_rad=jnp.asarray(np.deg2rad(initial.plane_angle_deg)),
    )


@eqx.filter_jit
def _circular_flow(atmosphere, orbit, altitude_m):
    # one compiled function per shape instead of a compilation per eager jnp operation
    density = atmosphere.density(altitude_m)
    speed = orbit.speed(altitude_m)
    return density, speed, orbit.orbital_rate(altitude_m), 0.5 * density * speed**2


def circular_flow(atmosphere_section, altitudes_km, mu_m3_s2=None, earth_radius_m=None) -> dict[str, np.ndarray]:
    """Density, speed, orbital rate and dynamic pressure of circular orbits at ``altitudes_km``.

    docs/models.md#orbit-and-atmosphere: ``V = sqrt(μ/(R_E+H))``, ``ω_orb = sqrt(μ/(R_E+H)³)``, ``q = ρ(H) V²/2`` — the
    flow of the paper's analysis (the atmosphere's rotation is ignored). ``μ`` and ``R_E``
    default to the constants of :mod:`aerostab.constants`. Returns numpy arrays (SI) keyed
    ``altitude_m, density_kg_m3, speed_m_s, orbital_rate_rad_s, dynamic_pressure_Pa``.
    """
    altitude_m = np.asarray(altitudes_km, dtype=float) * 1e3
    options = {}
    if mu_m3_s2 is not None:
        options["mu_m3_s2"] = mu_m3_s2
    if earth_radius_m is not None:
        options["earth_radius_m"] = earth_radius_m
    orbit = CircularOrbit(0.0, corotation=False, **options)
    density, speed, rate, pressure = _circular_flow(
        build_atmosphere(atmosphere_section), orbit, jnp.asarray(altitude_m)
    )
    return dict(
        altitude_m=altitude_m,
        density_kg_m3=np.asarray(density),
        speed_m_s=np.asarray(speed),
        orbital_rate_rad_s=np.asarray(rate),
        dynamic_pressure_Pa=np.asarray(pressure),
    )


def orbit_flow(study) -> dict[str, np.ndarray]:
    """:func:`circular_flow` at a case's own orbit (``orbit.altitude_km``, its μ and R_E): arrays of one value."""
    orbit = study.orbit
    return circular_flow(
        study.environment.atmosphere,
        [orbit.altitude_km],
        mu_m3_s2=orbit.mu_m3_s2,
        earth_radius_m=orbit.earth_radius_km * 1e3,
    )
