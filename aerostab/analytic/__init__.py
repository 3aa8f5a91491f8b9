"""Closed-form laws of the paper, vectorised and differentiable JAX functions in SI units.

The laws are stated in ``docs/models.md#analytic-laws``.

- :mod:`~aerostab.analytic.moment`: moment characteristics (1)-(7), fit coefficients a_nk, m_nk.
- :mod:`~aerostab.analytic.planar`: model (8), energy (9), α_max (10), laws (11), (12).
- :mod:`~aerostab.analytic.spatial`: precession, elliptic solution (13)-(14), frequencies (15)-(16).
- :mod:`~aerostab.analytic.elliptic`: K(k), F(φ, k), Jacobi sn/cn/dn (modulus k).
- :mod:`~aerostab.analytic.resonance`: relations (17), critical roll rates (19)-(21).
- :mod:`~aerostab.analytic.design`: design bounds (22), (23) and their inverses.
- :mod:`~aerostab.analytic.scaling`: ballistic coefficient, moment ratio map, similarity, orbit decay.
"""

from aerostab.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    globals(),
    {
        "aerostab.analytic.design": (
            "allowed_rate_max_uniform",
            "allowed_sigma_rayleigh",
            "design_aerodynamic_coefficient",
            "design_parameter",
            "required_design_parameter_rayleigh",
            "required_design_parameter_uniform",
        ),
        "aerostab.analytic.moment": (
            "approximation_max_error",
            "fit_coefficient_a_nk",
            "fit_coefficient_m_nk",
            "moment_averaged",
            "moment_coefficient_m0",
            "moment_resonant_mean",
            "moment_resonant_perturbation",
            "moment_sinusoidal",
            "moment_spatial",
        ),
        "aerostab.analytic.planar": (
            "alpha_max",
            "coefficient_a",
            "coefficient_c",
            "cos_alpha_max",
            "energy",
            "potential_barrier",
            "rayleigh_cdf",
            "rayleigh_pdf",
            "rayleigh_quantile",
            "tumbling_rate_threshold",
            "uniform_cdf",
            "uniform_pdf",
            "uniform_quantile",
        ),
        "aerostab.analytic.resonance": (
            "RESONANCE_PRECESSION",
            "RESONANCE_RELATIONS",
            "critical_roll_rates",
            "resonance_detuning",
        ),
        "aerostab.analytic.scaling": (
            "ScaledSpacecraft",
            "angular_acceleration_ratio",
            "ballistic_coefficient",
            "ballistic_coefficient_ratio",
            "decay_rate",
            "integrate_decay",
            "lifetime",
            "margin_boundary",
            "max_aero_to_max_gravity_ratio",
            "max_aerodynamic_moment",
            "max_gravity_gradient_moment",
            "mean_projected_area",
            "projected_area",
            "scale_spacecraft_parameters",
        ),
        "aerostab.analytic.spatial": (
            "EllipticParameters",
            "alpha_rate",
            "cos_alpha_extrema",
            "elliptic_initial_value_solution",
            "elliptic_parameters",
            "elliptic_solution",
            "momentum_projections",
            "omega_a",
            "oscillation_frequency",
            "precession_type",
            "small_k_solution",
            "spin_rate_lambda",
            "time_of_alpha_max",
        ),
        "aerostab.analytic.elliptic": (
            "carlson_rf",
            "ellipf",
            "ellipk",
            "jacobi_cn",
            "jacobi_dn",
            "jacobi_elliptic",
            "jacobi_sn",
        ),
    },
)
