"""detumbling.csv keyed by case index, detumbling_cases.csv holding the labels: written, then read back.

Hand-made records (known values, no simulation) go through the kinds' table functions and
:func:`aerostab.results.write_table`; the figures' reader
(:func:`aerostab.plotting.detumbling.read_detumbling`) must find every case with exactly its
rows, whatever the labels look like (commas, quotes, a number, the long labels of a sweep).
"""

import types

import numpy as np
import pytest

from aerostab.plotting.detumbling import read_detumbling
from aerostab.results import read_table, write_table
from aerostab.study.kinds.magnetic.tables import CaseRun, cases_table, output_indices, time_series_table

LABELS = [
    "initial.rates.magnitude_deg_s=10, control.bdot.dt_measure_s=0.5, control.bdot.dt_control_s=0.5",
    'rods "alone", slow',
    "10",
    "B-dot",
]


def _run(index: int, label: str, n_real: int, n_records: int, output_step_s: float) -> CaseRun:
    """A case whose records encode (case, realisation, record): rate = 100 case + 10 realisation + record/1000."""
    time_s = np.arange(n_records) * 0.75
    realisation = np.arange(n_real)[:, None]
    record = np.arange(n_records)[None, :]
    rate = 100.0 * index + 10.0 * realisation + record / 1000.0
    study = types.SimpleNamespace(simulation=types.SimpleNamespace(output_step_s=output_step_s))
    return CaseRun(
        label=label,
        study=study,
        omega0_deg_s=float(index),
        time_s=time_s,
        rate_deg_s=rate,
        alpha_deg=rate + 0.5,
        kinetic_energy_J=np.full(n_records, float(index)),
        dipole_A_m2=np.stack([np.full(n_records, float(index))] * 3, axis=1),
        final_state=np.zeros((n_real, 9)),
        failed=np.zeros(n_real, dtype=bool),
        initial_rates_deg_s=np.zeros((n_real, 3)),
    )


def _entry(index: int, label: str, n_real: int) -> dict:
    quantiles = {p: None for p in ("0.05", "0.25", "0.5", "0.75", "0.95")}
    return dict(
        label=label,
        omega0_deg_s=float(index),
        dt_measure_s=0.5,
        dt_compute_s=0.1,
        dt_control_s=1.0 + index,
        dt_delay_s=0.25,
        gain=2e4,
        dipole_limit_A_m2=0.1,
        control="bdot",
        rods=False,
        realisations=n_real,
        failed=0,
        damping_time_s=None,
        final_rate_deg_s=1.0,
        initial_rate_deg_s=float(index),
        max_rate_deg_s=float(index),
        spun_up=False,
        spun_up_fraction=0.0,
        damped_fraction=0.0,
        damping_time_s_quantiles=quantiles,
    )


@pytest.fixture
def written(tmp_path):
    shapes = [(1, 40, 5.0), (3, 25, 2.0), (2, 7, 1.0), (1, 60, 10.0)]  # realisations, records, output step
    runs = [_run(i, label, *shape) for i, (label, shape) in enumerate(zip(LABELS, shapes, strict=True))]
    entries = [_entry(i, label, shape[0]) for i, (label, shape) in enumerate(zip(LABELS, shapes, strict=True))]
    write_table(tmp_path / "detumbling.csv", time_series_table(runs))
    write_table(tmp_path / "detumbling_cases.csv", cases_table(entries))
    return tmp_path, runs


def test_reader_finds_every_case_and_its_rows(written):
    folder, runs = written
    cases, series = read_detumbling(folder)
    assert list(cases["label"]) == LABELS and list(cases["case_index"]) == [0.0, 1.0, 2.0, 3.0]
    np.testing.assert_array_equal(cases["dt_control_s"], [1.0, 2.0, 3.0, 4.0])  # the parameters, once per case
    assert len(series) == len(LABELS)
    for index, (part, run) in enumerate(zip(series, runs, strict=True)):
        rows = output_indices(run.time_s, run.study.simulation.output_step_s)
        np.testing.assert_array_equal(part["t_s"], run.time_s[rows])
        # realisation 0 of this case, nothing of another case
        np.testing.assert_allclose(part["rate_deg_s"], 100.0 * index + rows / 1000.0, rtol=0, atol=1e-9)
        np.testing.assert_allclose(part["alpha_deg"], 100.0 * index + rows / 1000.0 + 0.5, rtol=0, atol=1e-9)
        n_real = run.rate_deg_s.shape[0]
        median = 100.0 * index + 10.0 * np.median(np.arange(n_real)) + rows / 1000.0
        np.testing.assert_allclose(part["rate_q50_deg_s"], median, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(part["kinetic_energy_J"], float(index))
        assert "case_index" not in part and "label" not in part


def test_rows_carry_a_small_index_not_the_label(written):
    folder, _ = written
    table = read_table(folder / "detumbling.csv", text_columns=())
    assert list(table)[:2] == ["case_index", "t_s"] and "label" not in table
    assert set(np.unique(table["case_index"])) == {0.0, 1.0, 2.0, 3.0}
    assert LABELS[0] not in (folder / "detumbling.csv").read_text()  # the long label is written once, elsewhere
    assert (folder / "detumbling_cases.csv").read_text().count(LABELS[0]) == 1


def test_reader_still_reads_folders_with_labels_on_every_row(written):
    """Folders written before the case index (the label on every row, no case column) read the same."""
    folder, _ = written
    new_cases, new_series = read_detumbling(folder)
    table = read_table(folder / "detumbling.csv", text_columns=())
    old = {"label": np.array(LABELS, dtype=object)[table.pop("case_index").astype(int)], **table}
    write_table(folder / "detumbling.csv", old)
    cases = read_table(folder / "detumbling_cases.csv", text_columns=("label",))
    del cases["case_index"]
    write_table(folder / "detumbling_cases.csv", cases)
    old_cases, old_series = read_detumbling(folder)
    assert list(old_cases["label"]) == LABELS
    for old_part, new_part in zip(old_series, new_series, strict=True):
        assert old_part.keys() == new_part.keys()
        for name in new_part:
            np.testing.assert_array_equal(old_part[name], new_part[name])


def test_rows_of_an_unknown_case_are_an_error(written):
    folder, _ = written
    cases = read_table(folder / "detumbling_cases.csv", text_columns=("label",))
    write_table(folder / "detumbling_cases.csv", {name: column[:3] for name, column in cases.items()})
    with pytest.raises(ValueError, match=r"rows of cases \[3\] not in detumbling_cases.csv"):
        read_detumbling(folder)
