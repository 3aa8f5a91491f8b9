"""``results.write_npz``: arrays written block by block read back as ``numpy.savez`` writes them whole."""

import numpy as np
import pytest

from aerostab.results import SavedArrays, StreamedArray, write_npz


def test_streamed_arrays_read_back_like_savez(tmp_path):
    rng = np.random.default_rng(1)
    arrays = {
        "alpha_max_deg": rng.standard_normal((2, 7)),
        "initial_rates_deg_s": rng.standard_normal((2, 7, 3)),
        "failed": rng.random((2, 7)) < 0.3,
        "case_labels": np.array(["low", "high"]),
    }
    streamed = {
        # uneven blocks of rows, as windows of a chunk store come
        "alpha_max_deg": StreamedArray(
            (2, 7), np.float64, lambda: [arrays["alpha_max_deg"].ravel()[:5], arrays["alpha_max_deg"].ravel()[5:]]
        ),
        "initial_rates_deg_s": StreamedArray(
            (2, 7, 3),
            np.float64,
            lambda: (arrays["initial_rates_deg_s"].reshape(-1, 3)[k : k + 4] for k in range(0, 14, 4)),
        ),
        "failed": StreamedArray((2, 7), np.bool_, lambda: [arrays["failed"]]),
        "case_labels": arrays["case_labels"],  # a plain array beside them
    }
    np.savez(tmp_path / "whole.npz", **arrays)
    write_npz(tmp_path / "streamed.npz", streamed)
    with np.load(tmp_path / "whole.npz") as whole, np.load(tmp_path / "streamed.npz") as read:
        assert sorted(read.files) == sorted(whole.files)
        for name in whole.files:
            np.testing.assert_array_equal(read[name], whole[name], strict=True)
    saved = SavedArrays(tmp_path / "streamed.npz", arrays)
    assert list(saved) == list(arrays) and len(saved) == 4
    np.testing.assert_array_equal(saved["failed"], arrays["failed"], strict=True)
    with pytest.raises(KeyError):
        saved["other"]


def test_blocks_that_do_not_fill_the_shape_are_an_error(tmp_path):
    short = StreamedArray((3, 2), np.float64, lambda: [np.zeros(5)])
    with pytest.raises(ValueError, match="5 values in its blocks, its shape"):
        write_npz(tmp_path / "short.npz", {"x": short})
