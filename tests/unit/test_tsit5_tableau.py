"""The Tsitouras 5(4) tableau written out in aerostab.simulate equals diffrax's, bit for bit.

diffrax is a dependency; its private table is read here only, in a test, so that the engine does
not depend on it while its results stay those of the same doubles.
"""

import numpy as np
import pytest
from diffrax._solver import tsit5

from aerostab.simulate import TSIT5_TABLEAU


def _bits(values) -> list[int]:
    return np.asarray(values, dtype=np.float64).view(np.int64).tolist()


def test_tsit5_coefficients_are_diffrax_bit_for_bit():
    reference = tsit5._tsit5_tableau
    stages = len(TSIT5_TABLEAU.b)
    assert stages == 6 and TSIT5_TABLEAU.order == 5
    assert _bits(TSIT5_TABLEAU.c) == _bits([0.0, *reference.c[: stages - 1]])
    assert _bits(TSIT5_TABLEAU.b) == _bits(reference.b_sol[:stages])
    assert reference.b_sol[stages] == 0.0  # the 7th (FSAL) stage has no weight in the solution
    for i, row in enumerate(TSIT5_TABLEAU.a):
        expected = [*reference.a_lower[i - 1], *[0.0] * (stages - i)] if i else [0.0] * stages
        assert _bits(row) == _bits(expected), f"row {i}"


def test_tsit5_rows_sum_to_the_nodes():
    """The pair satisfies c_i = Σ_j a_ij (to rounding): a check of the written-out values themselves."""
    for c, row in zip(TSIT5_TABLEAU.c, TSIT5_TABLEAU.a, strict=True):
        assert sum(row) == pytest.approx(c, abs=1e-14)
    assert sum(TSIT5_TABLEAU.b) == pytest.approx(1.0, abs=1e-14)
