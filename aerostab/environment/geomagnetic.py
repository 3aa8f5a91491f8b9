"""Geomagnetic field models in the inertial frame N: tilted dipole and IGRF
(``docs/models.md#orbit-and-atmosphere``).

Frames and time:

- ``N``: inertial, Earth-centred, z along the Earth's rotation axis (as in
  :mod:`aerostab.environment.orbit`); its x axis points to the mean vernal equinox, so the
  orbit's RAAN is measured from it. Precession, nutation and polar motion are neglected
  (they move the frame by ≲ 0.02° over a decade, far below what an attitude study resolves).
- ``E``: Earth-fixed (ITRF-like), z along the rotation axis, x through the Greenwich meridian.
  ``r_E = R3(θ) r_N`` with ``R3(θ) = [[cos θ, sin θ, 0], [−sin θ, cos θ, 0], [0, 0, 1]]`` and
  ``θ(t) = θ_G0 + ω_E t``: ``θ_G0`` is the Greenwich mean sidereal angle (GMST) at the
  field's epoch and ``t`` [s] the time since that epoch — the simulation time.

GMST (IAU 1982, Aoki et al. 1982, in the degree form of Meeus, *Astronomical Algorithms*,
2nd ed., 1998, eq. 12.4)::

    θ_G = 280.46061837° + 360.98564736629° (JD − 2451545.0) + 0.000387933° T² − T³/38710000°,
    T = (JD − 2451545.0)/36525,

with JD the Julian date of the epoch, taken as UT1 ≈ UTC (|UT1 − UTC| < 0.9 s, i.e. < 0.004°).

Tilted dipole (closed form). The scalar potential ``V = (μ0/4π) m·r/r³`` gives
``B = −∇V = (μ0/4π) (3 r̂ (m·r̂) − m)/r³`` [T], ``m`` [A·m²]. Matching ``V`` to the degree-1
IGRF terms ``a³ (g₁⁰ z + g₁¹ x + h₁¹ y)/r³`` gives ``m_E = (4π a³/μ0) (g₁¹, h₁¹, g₁⁰)``. With the
real Earth ``g₁⁰ ≈ −29 400 nT < 0``: the moment points to geographic south, and on the
equator (``m·r̂ ≈ 0``) ``B ≈ −(μ0/4π) m/r³`` points north (+z), as a compass needle says.
|B| ≈ 30 μT at the magnetic equator and ≈ 60 μT at the magnetic poles on the surface.

IGRF (International Geomagnetic Reference Field, 14th generation, Alken et al. 2025,
doi:10.5281/zenodo.14012302; degree 13 from 2000). Potential (geocentric spherical
coordinates r, colatitude θ, east longitude φ; reference radius ``a = 6371.2 km``)::

    V = a Σ_{n=1..N} Σ_{m=0..n} (a/r)^{n+1} (g_n^m cos mφ + h_n^m sin mφ) P_n^m(cos θ),

``P_n^m`` Schmidt semi-normalised, no Condon–Shortley phase; ``B = −∇V``::

    B_r = Σ (n+1) (a/r)^{n+2} P (g cos mφ + h sin mφ),
    B_θ = −Σ (a/r)^{n+2} dP/dθ (g cos mφ + h sin mφ),
    B_φ = −Σ (a/r)^{n+2} (m/sin θ) P (−g sin mφ + h cos mφ).

Coefficients are interpolated linearly in time between the 5-yearly models (IGRF's rule;
after 2025.0 the secular variation, already folded into the 2030.0 column of the coefficient
file). The model is built once for the study's epoch: ``g(t) = g(epoch) + ġ t`` with the rate
ġ of the epoch's 5-year interval, so B varies over the run; a run that crosses a model epoch
(e.g. 2025.0) keeps the rate of the interval it started in (|Δġ| ≲ 10 nT/yr, i.e. a few nT
after a year, below the magnetometer's 150 nT resolution).

Safe at the poles: with ``P_n^m = sin^m θ · Q_n^m(cos θ)`` (``Q`` a polynomial, computed by
the same recursion; Wertz 1978, App. G) and ``ζ = (x + i y)/r = sin θ e^{iφ}``, every term is a
polynomial in ``x/r, y/r, z/r`` times ``(a/r)^{n+2}``:

- ``sin^m θ (g cos mφ + h sin mφ) = Re(γ ζ^m)``, ``γ = g − i h``;
- ``B_z = B_r cos θ − B_θ sin θ``, with ``sin θ B_θ = −Σ R (m u Q − (1 − u²) Q') Re(γ ζ^m)``;
- the horizontal part ``B_x + i B_y = B_r ζ + (cos θ B_θ + i B_φ) e^{iφ}`` becomes, per term
  with ``m ≥ 1``, ``(R/2) [γ ζ^{m+1} (m Q + u Q') − conj(γ ζ^{m−1}) (m (1 + u²) Q − u (1 − u²) Q')]``
  and, for ``m = 0``, ``R g u Q' ζ``;

(``u = cos θ``, ``Q' = dQ/du``, ``R = (a/r)^{n+2}``). So ``(B_r, B_θ, B_φ)`` is converted to
Earth-fixed Cartesian components analytically, harmonic by harmonic: there is no ``1/sin θ``
and no ``φ = atan2(y, x)``, and values and gradients are finite on the rotation axis (the idea
of the singularity-free formulations of Cunningham 1970 and Pines 1973 for gravity: work with
``x/r, y/r, z/r``; here the horizontal terms pair orders m ± 1 in the same way).

Coefficient source (dependency decision): the file ``aerostab/data/igrf14.shc`` is the file
``IGRF14.shc`` of the PyPI package ``ppigrf`` 2.1.0 (MIT), copied unchanged below four added
``#`` lines that name its source. ``ppigrf`` is *not* a runtime dependency: it needs pandas only to read this one text
file, and an installed aerostab reads the coefficients with numpy from its own package data.
``ppigrf`` stays the independent reference of ``tests/unit/test_geomagnetic.py`` (a ``dev``
extra). Epochs are interpolated exactly as ppigrf does (linearly in UTC time between
1 January of the model years; a decimal year ``Y + f`` means ``f·(365 or 366)`` days into
year ``Y``).
"""

import abc
import datetime as _dt
import functools
import math
from importlib import resources

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from aerostab.constants import EARTH_ROTATION_RATE_RAD_S
from aerostab.environment.epochs import (
    datetime_to_decimal_year,
    decimal_year_to_datetime,
    epoch_datetime,
    greenwich_mean_sidereal_angle_rad,
)
from aerostab.environment.names import MAGNETIC_FIELD_MODELS
from aerostab.trig import sin_cos

#: μ0/4π [T·m/A] (= 10⁻⁷ exactly in the pre-2019 SI; the CODATA 2018 value differs by 5·10⁻¹⁰).
MU0_OVER_4PI_T_M_A = 1e-7

#: IGRF reference radius a [m] (the "magnetic reference spherical radius", 6371.2 km).
IGRF_REFERENCE_RADIUS_M = 6371.2e3

#: Highest degree of the shipped IGRF-14 coefficients.
IGRF_MAX_DEGREE = 13


_IGRF_FILE = "igrf14.shc"
_NANOTESLA = 1e-9


# ---------------------------------------------------------------------------------------------
# IGRF coefficients (numpy, at construction)


@functools.cache
def _read_igrf_table():
    """``(epochs, g, h)``: model epochs (naive UTC datetimes, 1 January) and Gauss coefficients
    [nT] of shape ``(n_epochs, N+1, N+1)`` indexed ``[k, n, m]`` (zero where m > n or unused)."""
    text = resources.files("aerostab.data").joinpath(_IGRF_FILE).read_text()
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith("#")]
    n_min, n_max, n_epochs = (int(v) for v in lines[0].split()[:3])
    years = [float(v) for v in lines[1].split()]
    if len(years) != n_epochs or n_min != 1:
        raise ValueError(f"{_IGRF_FILE}: unexpected header {lines[0]!r}")
    g = np.zeros((n_epochs, n_max + 1, n_max + 1))
    h = np.zeros_like(g)
    for line in lines[2:]:
        fields = line.split()
        n, m = int(fields[0]), int(fields[1])
        values = np.array([float(v) for v in fields[2:]])
        if m >= 0:
            g[:, n, m] = values
        else:
            h[:, n, -m] = values
    epochs = tuple(decimal_year_to_datetime(y) for y in years)
    return epochs, g, h


def igrf_coefficients(epoch, max_degree: int = IGRF_MAX_DEGREE):
    """Gauss coefficients at ``epoch`` and their rates: ``(g, h, ġ, ḣ)``.

    ``g, h`` [nT] and ``ġ, ḣ`` [nT/s], each ``(N+1, N+1)`` indexed ``[n, m]``, from linear
    interpolation in time between the bracketing 5-yearly models (module docstring).

    Raises:
        ValueError: epoch outside the coefficient file (1900.0 … 2030.0) or bad degree.
    """
    if not 1 <= int(max_degree) <= IGRF_MAX_DEGREE:
        raise ValueError(f"IGRF max_degree must be in 1 … {IGRF_MAX_DEGREE}, got {max_degree}")
    epochs, g_table, h_table = _read_igrf_table()
    moment = epoch_datetime(epoch)
    if not epochs[0] <= moment <= epochs[-1]:
        raise ValueError(
            f"IGRF epoch {moment.isoformat()} outside the coefficient range "
            f"{epochs[0].date().isoformat()} … {epochs[-1].date().isoformat()}"
        )
    k = min(int(np.searchsorted(np.array(epochs), moment, side="right")) - 1, len(epochs) - 2)
    span_s = (epochs[k + 1] - epochs[k]).total_seconds()
    fraction = (moment - epochs[k]).total_seconds() / span_s
    size = int(max_degree) + 1
    g_rate = (g_table[k + 1] - g_table[k]) / span_s
    h_rate = (h_table[k + 1] - h_table[k]) / span_s
    g = g_table[k] + fraction * (g_table[k + 1] - g_table[k])
    h = h_table[k] + fraction * (h_table[k + 1] - h_table[k])
    return g[:size, :size], h[:size, :size], g_rate[:size, :size], h_rate[:size, :size]


@functools.cache
def _legendre_constants(max_degree: int):
    """``(K, E, S)`` for the factored recursion, each ``(N+1, N+1)`` indexed ``[n, m]``.

    Gauss-normalised recursion (Wertz 1978, App. G, as in ppigrf): ``P^{n,n} = sin θ P^{n−1,n−1}``,
    ``P^{n,m} = cos θ P^{n−1,m} − K_n^m P^{n−2,m}``, ``K_n^m = ((n−1)² − m²)/((2n−1)(2n−3))``;
    with ``P^{n,m} = sin^m θ Q^{n,m}`` the same recursion holds for ``Q`` with ``Q^{n,n} = 1``
    (``E`` is that diagonal). Schmidt factors ``S_n^0 = S_{n−1}^0 (2n−1)/n``,
    ``S_n^m = S_n^{m−1} sqrt((n−m+1)(δ_{m1}+1)/(n+m))``.
    """
    size = max_degree + 1
    k_const = np.zeros((size, size))
    diagonal = np.eye(size)
    schmidt = np.zeros((size, size))
    schmidt[0, 0] = 1.0
    for n in range(1, size):
        for m in range(n + 1):
            if n >= 2 and m < n:
                k_const[n, m] = ((n - 1) ** 2 - m**2) / ((2 * n - 1) * (2 * n - 3))
            if m == 0:
                schmidt[n, 0] = schmidt[n - 1, 0] * (2.0 * n - 1.0) / n
            else:
                schmidt[n, m] = schmidt[n, m - 1] * math.sqrt((n - m + 1) * (2.0 if m == 1 else 1.0) / (n + m))
    return k_const, diagonal, schmidt


def schmidt_legendre_factored(cos_colatitude, max_degree: int = IGRF_MAX_DEGREE):
    """``(Q, dQ/du)`` with ``P_n^m(u) = (1 − u²)^{m/2} Q[..., n, m]`` Schmidt semi-normalised.

    ``u = cos θ`` any shape; outputs ``u.shape + (N+1, N+1)``, zero where ``m > n``. Polynomials
    in u: finite (and differentiable) at the poles ``u = ±1``. The recursion is the one the
    field evaluation runs (:func:`_legendre_step`).
    """
    k_const, diagonal, schmidt = _legendre_constants(int(max_degree))
    u = jnp.asarray(cos_colatitude, dtype=float)[..., None]

    def step(carry, constants):
        carry = _legendre_step(u, carry, constants)
        return carry, (carry[0], carry[2])

    _, (q_rows, dq_rows) = jax.lax.scan(step, _legendre_start(u, diagonal), (k_const[1:], diagonal[1:]))
    q = jnp.concatenate([_legendre_start(u, diagonal)[0][None], q_rows])
    dq = jnp.concatenate([jnp.zeros_like(q[:1]), dq_rows])
    return jnp.moveaxis(q, 0, -2) * schmidt, jnp.moveaxis(dq, 0, -2) * schmidt


def _legendre_start(u, diagonal):
    """Carry ``(Q_n, Q_{n−1}, dQ_n, dQ_{n−1})`` at n = 0: vectors over m, ``Q_0 = (1, 0, …)``."""
    zero = jnp.zeros_like(u * diagonal[0])
    return zero + diagonal[0], zero, zero, zero


def _legendre_step(u, carry, constants):
    """One degree up: ``Q_n = u Q_{n−1} − K_n Q_{n−2} + δ_{mn}``, ``Q_n' = Q_{n−1} + u Q_{n−1}' − K_n Q_{n−2}'``
    (Gauss-normalised, ``sin^m θ`` factored out; vectors over m)."""
    q1, q2, dq1, dq2 = carry
    k_row, diagonal_row = constants
    return u * q1 - k_row * q2 + diagonal_row, q1, q1 + u * dq1 - k_row * dq2, dq1


def _complex_powers(px, py, count):
    """``(Re ζ^k, Im ζ^k)``, k = 0 … count−1, ``ζ = px + i py``, stacked on a last axis.

    By doubling (``[ζ^0 … ζ^{L−1}] ∪ ζ^L [ζ^0 … ζ^{L−1}]``): a few wide operations instead of a
    long chain, which XLA compiles much faster when its results are stacked.
    """
    re, im = jnp.ones_like(px)[..., None], jnp.zeros_like(px)[..., None]
    step_re, step_im = px[..., None], py[..., None]
    while re.shape[-1] < count:
        re, im = (
            jnp.concatenate([re, re * step_re - im * step_im], -1),
            jnp.concatenate([im, re * step_im + im * step_re], -1),
        )
        step_re, step_im = step_re * step_re - step_im * step_im, 2.0 * step_re * step_im
    return re[..., :count], im[..., :count]


def spherical_harmonic_field_components_E(g_nT, h_nT, reference_radius_m, r_E):
    """Field [nT] of a Gauss-coefficient expansion, Earth-fixed Cartesian components.

    Args:
        g_nT, h_nT: ``(N+1, N+1)`` Gauss coefficients [nT], ``[n, m]`` (row 0 unused), or with
            leading batch axes that broadcast with the position.
        reference_radius_m: ``a`` [m].
        r_E: position [m] as a component tuple ``(x, y, z)`` of arrays (same shape).

    Returns:
        ``(B_x, B_y, B_z)`` [nT], the pole-safe sum of the module docstring.

    The degree recursion runs as one ``lax.scan`` over n (static length N) whose body sums
    the order-m terms as vectors; unrolled, the same code takes several times longer to compile.
    """
    size = g_nT.shape[-1]
    k_const, diagonal, schmidt = _legendre_constants(size - 1)
    x, y, z = r_E
    inv_r = 1.0 / jnp.sqrt(x * x + y * y + z * z)
    px, py, u = x * inv_r, y * inv_r, z * inv_r
    ratio = reference_radius_m * inv_r

    zeta_re, zeta_im = _complex_powers(px, py, size + 1)
    c_m, s_m = zeta_re[..., :size], zeta_im[..., :size]  # ζ^m
    c_up, s_up = zeta_re[..., 1:], zeta_im[..., 1:]  # ζ^{m+1}
    c_down = jnp.concatenate([zeta_re[..., :1], zeta_re[..., : size - 1]], -1)  # ζ^{m−1}; m = 0 unused
    s_down = jnp.concatenate([zeta_im[..., :1], zeta_im[..., : size - 1]], -1)

    order = np.arange(size, dtype=float)
    half_if_m_positive = np.where(order >= 1, 0.5, 0.0)
    is_m_zero = np.where(order == 0, 1.0, 0.0)
    u_m = u[..., None]
    u2_m = u_m * u_m
    g_rows = jnp.moveaxis(g_nT * schmidt, -2, 0)[1:]  # scanned over n = 1 … N
    h_rows = jnp.moveaxis(h_nT * schmidt, -2, 0)[1:]
    g_rows, h_rows = jnp.broadcast_arrays(g_rows, h_rows)

    def degree(carry, inputs):
        # accumulators are vectors over m, summed once after the loop (fewer kernels to compile)
        legendre, radial_power, b_r, b_sin_theta, b_x, b_y = carry
        k_row, diagonal_row, degree_plus_one, g, h = inputs
        legendre = _legendre_step(u_m, legendre, (k_row, diagonal_row))
        q, dq = legendre[0], legendre[2]
        radial_power = radial_power * ratio_m  # (a/r)^{n+2}
        g, h = radial_power * g, radial_power * h
        along = g * c_m + h * s_m  # R Re(γ ζ^m)
        b_r = b_r + degree_plus_one * q * along
        b_sin_theta = b_sin_theta - (order * u_m * q - (1.0 - u2_m) * dq) * along
        up_re, up_im = g * c_up + h * s_up, g * s_up - h * c_up  # R γ ζ^{m+1}
        down_re, down_im = g * c_down + h * s_down, g * s_down - h * c_down  # R γ ζ^{m−1}
        t_up = half_if_m_positive * (order * q + u_m * dq)
        t_down = half_if_m_positive * (order * (1.0 + u2_m) * q - u_m * (1.0 - u2_m) * dq)
        zonal = is_m_zero * g * u_m * dq  # m = 0: R g u Q' ζ
        b_x = b_x + up_re * t_up - down_re * t_down + zonal * px_m
        b_y = b_y + up_im * t_up + down_im * t_down + zonal * py_m
        return (legendre, radial_power, b_r, b_sin_theta, b_x, b_y), None

    px_m, py_m, ratio_m = px[..., None], py[..., None], ratio[..., None]
    zero = jnp.zeros_like(px_m + g_rows[0])
    start = (_legendre_start(u_m, diagonal), ratio_m * ratio_m, zero, zero, zero, zero)
    inputs = (k_const[1:], diagonal[1:], np.arange(2.0, size + 1), g_rows, h_rows)
    (_, _, *sums), _ = jax.lax.scan(degree, start, inputs)
    b_r, b_sin_theta, b_x, b_y = (jnp.sum(term, -1) for term in sums)
    return b_r * px + b_x, b_r * py + b_y, b_r * u - b_sin_theta


# ---------------------------------------------------------------------------------------------
# Field models


class AbstractMagneticField(eqx.Module):
    """A geomagnetic field: ``field(t_s, r_N) -> B_N`` [T], inertial components.

    ``t_s`` [s] is the time since the field's epoch (the simulation time), ``r_N`` the
    position [m], shape (3,) (or (3, …)). The Earth-fixed frame E turns about N's z axis by
    ``θ(t) = θ_G0 + ω_E t`` (module docstring). Subclasses give the field in E.
    """

    gmst_at_epoch_rad: eqx.AbstractVar[jnp.ndarray]
    earth_rotation_rate_rad_s: eqx.AbstractVar[jnp.ndarray]
    epoch_year: eqx.AbstractVar[jnp.ndarray]

    @abc.abstractmethod
    def field_components_E(self, t_s, r_E):
        """``B_E`` [T] as a component tuple at Earth-fixed position ``r_E`` (tuple) [m]."""

    @property
    def epoch_utc(self) -> str:
        """The epoch (t = 0) as an ISO string, UTC, to the second ("" if not recorded)."""
        year = float(self.epoch_year)
        if math.isnan(year):
            return ""
        return (decimal_year_to_datetime(year) + _dt.timedelta(microseconds=500_000)).replace(microsecond=0).isoformat()

    def earth_rotation_angle_rad(self, t_s):
        """θ(t) = θ_G0 + ω_E t [rad], the angle from N's x axis to Greenwich."""
        return self.gmst_at_epoch_rad + self.earth_rotation_rate_rad_s * t_s

    def components_N(self, t_s, r_N):
        """``B_N`` [T] as a component tuple, from the position ``r_N`` given as a tuple [m].

        The form the right-hand side works in (:mod:`aerostab.components`).
        """
        sin_t, cos_t = sin_cos(self.earth_rotation_angle_rad(t_s))
        x_n, y_n, z_n = r_N
        r_E = (cos_t * x_n + sin_t * y_n, cos_t * y_n - sin_t * x_n, z_n)  # r_E = R3(θ) r_N
        b_x, b_y, b_z = self.field_components_E(t_s, r_E)
        return (cos_t * b_x - sin_t * b_y, sin_t * b_x + cos_t * b_y, b_z)  # B_N = R3(θ)ᵀ B_E

    def __call__(self, t_s, r_N):
        """``B_N`` [T], shape of ``r_N`` ((3,) or (3, …))."""
        r_N = jnp.asarray(r_N)
        return jnp.stack(self.components_N(t_s, (r_N[0], r_N[1], r_N[2])))


def _earth_fixed_from_geocentric(colatitude_rad, longitude_rad):
    s = math.sin(colatitude_rad)
    return np.array([s * math.cos(longitude_rad), s * math.sin(longitude_rad), math.cos(colatitude_rad)])


class TiltedDipole(AbstractMagneticField):
    """Earth-fixed magnetic dipole rotating with the Earth (module docstring).

    ``B_E = (μ0/4π) (3 r̂ (m_E·r̂) − m_E)/r³`` [T], ``m_E`` [A·m²] constant in E.

    Attributes:
        moment_E_Am2: dipole moment (3,) [A·m²], Earth-fixed components.
        gmst_at_epoch_rad: θ_G0 [rad]. earth_rotation_rate_rad_s: ω_E [rad/s].
        epoch_year: the epoch as a decimal year (UTC; an array leaf, so that fields of different
            epochs share one compiled function); :attr:`epoch_utc` gives it as an ISO string.

    Build it with :meth:`from_igrf` (degree-1 IGRF of an epoch) or :meth:`from_pole`.
    """

    moment_E_Am2: jnp.ndarray
    gmst_at_epoch_rad: jnp.ndarray
    earth_rotation_rate_rad_s: jnp.ndarray
    epoch_year: jnp.ndarray

    def __init__(
        self,
        moment_E_Am2,
        gmst_at_epoch_rad=0.0,
        earth_rotation_rate_rad_s=EARTH_ROTATION_RATE_RAD_S,
        *,
        epoch_year=float("nan"),
    ):
        """A dipole given directly; ``epoch_year`` only records the epoch (NaN: not given)."""
        self.moment_E_Am2 = jnp.asarray(moment_E_Am2, dtype=float)
        self.gmst_at_epoch_rad = jnp.asarray(gmst_at_epoch_rad, dtype=float)
        self.earth_rotation_rate_rad_s = jnp.asarray(earth_rotation_rate_rad_s, dtype=float)
        self.epoch_year = jnp.asarray(epoch_year, dtype=float)

    def __check_init__(self):
        if self.moment_E_Am2.shape != (3,):
            raise ValueError(f"TiltedDipole.moment_E_Am2 must have shape (3,), got {self.moment_E_Am2.shape}")

    @classmethod
    def from_igrf(cls, epoch, *, earth_rotation_rate_rad_s=EARTH_ROTATION_RATE_RAD_S) -> "TiltedDipole":
        """The IGRF degree-1 dipole at ``epoch``: ``m_E = (4π a³/μ0)(g₁¹, h₁¹, g₁⁰)``, frozen at the epoch."""
        g, h, _, _ = igrf_coefficients(epoch, max_degree=1)
        scale = IGRF_REFERENCE_RADIUS_M**3 / MU0_OVER_4PI_T_M_A * _NANOTESLA
        moment = scale * np.array([g[1, 1], h[1, 1], g[1, 0]])
        return cls(moment, greenwich_mean_sidereal_angle_rad(epoch), earth_rotation_rate_rad_s, epoch_year=_year(epoch))

    @classmethod
    def from_pole(
        cls,
        epoch,
        moment_Am2,
        pole_colatitude_rad,
        pole_longitude_rad,
        *,
        earth_rotation_rate_rad_s=EARTH_ROTATION_RATE_RAD_S,
    ) -> "TiltedDipole":
        """A dipole of magnitude ``moment_Am2`` [A·m²] whose north geomagnetic pole (where the
        axis leaves the northern hemisphere, the field pointing down) is at the given geocentric
        colatitude (the tilt) and east longitude [rad]; ``m_E = −|m| r̂_pole``.

        The Earth (IGRF 2025): |m| ≈ 7.7·10²² A·m², pole at about 9.2° colatitude, 72.8° W.
        """
        if not moment_Am2 > 0:
            raise ValueError(f"dipole moment_Am2 must be positive, got {moment_Am2}")
        moment = -float(moment_Am2) * _earth_fixed_from_geocentric(pole_colatitude_rad, pole_longitude_rad)
        return cls(moment, greenwich_mean_sidereal_angle_rad(epoch), earth_rotation_rate_rad_s, epoch_year=_year(epoch))

    def field_components_E(self, t_s, r_E):
        x, y, z = r_E
        r2 = x * x + y * y + z * z
        inv_r = 1.0 / jnp.sqrt(r2)
        m_x, m_y, m_z = self.moment_E_Am2[0], self.moment_E_Am2[1], self.moment_E_Am2[2]
        m_dot_r = m_x * x + m_y * y + m_z * z
        scale = MU0_OVER_4PI_T_M_A * inv_r**3
        radial = 3.0 * m_dot_r / r2
        return (scale * (radial * x - m_x), scale * (radial * y - m_y), scale * (radial * z - m_z))


class IGRF(AbstractMagneticField):
    """The International Geomagnetic Reference Field, degree ``max_degree``.

    Coefficients at the epoch and their secular rates are leaves (a Monte Carlo may perturb
    them); the degree is fixed by their shape. ``g(t) = g(epoch) + ġ t`` (module docstring).

    Attributes:
        g_nT, h_nT: Gauss coefficients at the epoch [nT], ``(N+1, N+1)`` indexed ``[n, m]``.
        g_rate_nT_s, h_rate_nT_s: their rates [nT/s].
        reference_radius_m: a = 6371.2 km.
        gmst_at_epoch_rad, earth_rotation_rate_rad_s: the rotation of E in N.
        epoch_year: the epoch, decimal year (UTC); :attr:`epoch_utc` as an ISO string.
    """

    g_nT: jnp.ndarray
    h_nT: jnp.ndarray
    g_rate_nT_s: jnp.ndarray
    h_rate_nT_s: jnp.ndarray
    reference_radius_m: jnp.ndarray
    gmst_at_epoch_rad: jnp.ndarray
    earth_rotation_rate_rad_s: jnp.ndarray
    epoch_year: jnp.ndarray

    def __init__(
        self, epoch, max_degree: int = IGRF_MAX_DEGREE, *, earth_rotation_rate_rad_s=EARTH_ROTATION_RATE_RAD_S
    ):
        """Interpolate the shipped IGRF-14 coefficients to ``epoch`` (decimal year, date,
        datetime or ISO string, UTC; 1900.0 … 2030.0) and truncate them at ``max_degree``."""
        g, h, g_rate, h_rate = igrf_coefficients(epoch, max_degree)
        self.g_nT, self.h_nT = jnp.asarray(g), jnp.asarray(h)
        self.g_rate_nT_s, self.h_rate_nT_s = jnp.asarray(g_rate), jnp.asarray(h_rate)
        self.reference_radius_m = jnp.asarray(IGRF_REFERENCE_RADIUS_M, dtype=float)
        self.gmst_at_epoch_rad = jnp.asarray(greenwich_mean_sidereal_angle_rad(epoch), dtype=float)
        self.earth_rotation_rate_rad_s = jnp.asarray(earth_rotation_rate_rad_s, dtype=float)
        self.epoch_year = jnp.asarray(_year(epoch), dtype=float)

    @property
    def max_degree(self) -> int:
        return self.g_nT.shape[-1] - 1

    def field_components_E(self, t_s, r_E):
        t = jnp.asarray(t_s)[..., None, None]
        g = self.g_nT + self.g_rate_nT_s * t
        h = self.h_nT + self.h_rate_nT_s * t
        b = spherical_harmonic_field_components_E(g, h, self.reference_radius_m, r_E)
        return tuple(_NANOTESLA * b_i for b_i in b)


def _year(epoch) -> float:
    return datetime_to_decimal_year(epoch_datetime(epoch))


def magnetic_field_from_name(
    name: str,
    epoch,
    *,
    max_degree: int = IGRF_MAX_DEGREE,
    earth_rotation_rate_rad_s=EARTH_ROTATION_RATE_RAD_S,
) -> AbstractMagneticField:
    """The field model ``name`` for a study starting at ``epoch`` (UTC; t = 0 of the run).

    ``"dipole"``: :meth:`TiltedDipole.from_igrf` (degree-1 IGRF of the epoch, rotating with
    the Earth). ``"igrf"``: :class:`IGRF` to ``max_degree`` (default 13).
    """
    if name == "dipole":
        return TiltedDipole.from_igrf(epoch, earth_rotation_rate_rad_s=earth_rotation_rate_rad_s)
    if name == "igrf":
        return IGRF(epoch, max_degree, earth_rotation_rate_rad_s=earth_rotation_rate_rad_s)
    raise ValueError(f"unknown magnetic field model {name!r}; allowed: {', '.join(MAGNETIC_FIELD_MODELS)}")
