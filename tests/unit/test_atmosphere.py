"""Atmosphere models (docs/models.md#orbit-and-atmosphere) against the CSV tables read with numpy and
the exponential formula."""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aerostab.environment import ExponentialAtmosphere, TabulatedAtmosphere, load_table_atmosphere

DATA = Path(__file__).resolve().parents[2] / "aerostab" / "data"
FILES = {"gost4401-81": "gost4401_81_density.csv", "us1976": "us1976_density.csv"}


def read_csv(name):
    lines = [line for line in (DATA / FILES[name]).read_text().splitlines() if line and not line.startswith("#")]
    header = lines[0].split(",")
    data = np.loadtxt(lines[1:], delimiter=",")
    return data[:, header.index("altitude_km")] * 1e3, data[:, header.index("density_kg_m3")]


@pytest.mark.parametrize("name", list(FILES))
def test_table_nodes_are_reproduced(name):
    altitude, density = read_csv(name)
    atmosphere = load_table_atmosphere(name)
    assert atmosphere.altitude_range_m == (altitude[0], altitude[-1])
    np.testing.assert_allclose(jax.vmap(atmosphere.density)(jnp.asarray(altitude)), density, rtol=1e-13)


@pytest.mark.parametrize("name", list(FILES))
def test_log_linear_between_nodes(name):
    """ρ(H) = ρ_i (ρ_{i+1}/ρ_i)^((H−H_i)/(H_{i+1}−H_i)) between neighbouring nodes."""
    altitude, density = read_csv(name)
    rng = np.random.default_rng(7)
    h = rng.uniform(altitude[0], altitude[-1], size=500)
    i = np.searchsorted(altitude, h, side="right") - 1
    i = np.minimum(i, len(altitude) - 2)
    w = (h - altitude[i]) / (altitude[i + 1] - altitude[i])
    expected = density[i] * (density[i + 1] / density[i]) ** w
    density_fn = jax.jit(jax.vmap(load_table_atmosphere(name).density))
    np.testing.assert_allclose(density_fn(jnp.asarray(h)), expected, rtol=1e-12)
    # a midpoint is the geometric mean of its nodes (not the arithmetic one)
    mid = 0.5 * (altitude[100] + altitude[101])
    assert float(density_fn(jnp.array([mid]))[0]) == pytest.approx(np.sqrt(density[100] * density[101]), rel=1e-13)


@pytest.mark.parametrize("name", list(FILES))
def test_outside_the_table_is_nan(name):
    altitude, _ = read_csv(name)
    atmosphere = load_table_atmosphere(name)
    outside = jnp.array([altitude[0] - 1.0, altitude[-1] + 1.0, -5e3, 5e6])
    assert np.all(np.isnan(jax.jit(jax.vmap(atmosphere.density))(outside)))
    assert np.isfinite(atmosphere.density(altitude[0])) and np.isfinite(atmosphere.density(altitude[-1]))


def test_gost_table_is_plausible():
    """Sanity of the shipped data itself: positive, strictly decreasing, ~1e-11 kg/m³ at 330 km."""
    altitude, density = read_csv("gost4401-81")
    assert np.all(np.diff(altitude) > 0) and np.all(density > 0) and np.all(np.diff(density) < 0)
    rho_330 = float(load_table_atmosphere("gost4401-81").density(330e3))
    assert 5e-12 < rho_330 < 2e-11


def test_exponential_model():
    atmosphere = ExponentialAtmosphere(
        rho0_kg_m3=jnp.asarray(1e-11), h0_m=jnp.asarray(330e3), scale_height_m=jnp.asarray(50e3)
    )
    h = np.array([150e3, 330e3, 400e3, 1500e3])
    np.testing.assert_allclose(
        jax.vmap(atmosphere.density)(jnp.asarray(h)), 1e-11 * np.exp(-(h - 330e3) / 50e3), rtol=1e-14
    )
    assert np.isnan(atmosphere.density(99e3)) and np.isnan(atmosphere.density(2001e3))
    assert atmosphere.altitude_range_m == (100e3, 2000e3)
    with pytest.raises(ValueError, match="positive"):
        ExponentialAtmosphere(rho0_kg_m3=jnp.asarray(-1.0), h0_m=jnp.asarray(0.0), scale_height_m=jnp.asarray(1.0))
    with pytest.raises(ValueError, match="positive"):
        ExponentialAtmosphere(rho0_kg_m3=jnp.asarray(1.0), h0_m=jnp.asarray(0.0), scale_height_m=jnp.asarray(0.0))


def test_unknown_table():
    with pytest.raises(ValueError, match="unknown atmosphere table"):
        load_table_atmosphere("msis")


@pytest.mark.parametrize("name", list(FILES))
def test_binary_search_and_uniform_grid_paths_agree(name):
    """A table built without the uniform-grid shortcut interpolates with jnp.interp: same values."""
    fast = load_table_atmosphere(name)
    general = TabulatedAtmosphere(fast.altitude_m, fast.log_density, name=fast.name, source=fast.source)
    altitude, _ = read_csv(name)
    h = jnp.asarray(np.concatenate([altitude[:50], np.random.default_rng(3).uniform(altitude[0], altitude[-1], 300)]))
    np.testing.assert_allclose(jax.vmap(general.density)(h), jax.vmap(fast.density)(h), rtol=1e-13)
