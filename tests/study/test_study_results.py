"""Results folders appear only when complete; tables and JSON round-trip."""

import json
import os

import numpy as np
import pytest

from aerostab.out_dir import ResultsFolder
from aerostab.results import jsonable, read_table, write_json, write_table, write_yaml
from aerostab.study.loader import parse_yaml


def _leftovers(parent):
    return sorted(p.name for p in parent.iterdir())


def test_folder_is_renamed_when_complete(tmp_path):
    final = tmp_path / "results" / "study"
    with ResultsFolder(final) as folder:
        assert folder.path.name == f".study.partial-{os.getpid()}"
        (folder.path / "summary.json").write_text("{}")
        assert not final.exists()
    assert (final / "summary.json").exists()
    assert _leftovers(final.parent) == ["study"]


@pytest.mark.parametrize("error", [RuntimeError("boom"), KeyboardInterrupt()])
def test_failed_run_leaves_nothing(tmp_path, error):
    final = tmp_path / "study"
    with pytest.raises(type(error)):
        with ResultsFolder(final) as folder:
            (folder.path / "trajectory.csv").write_text("t_s\n0\n")
            raise error
    assert _leftovers(tmp_path) == []


def _earlier_result(final):
    """An earlier results folder of aerostab's: summary.json and a provenance.json listing its files."""
    final.mkdir()
    (final / "summary.json").write_text("{}")
    (final / "old.csv").write_text("old")
    record = {"aerostab_version": "0.1.0", "files": ["old.csv", "provenance.json", "summary.json"]}
    (final / "provenance.json").write_text(json.dumps(record))


def test_existing_folder_replaced_only_when_the_new_one_is_complete(tmp_path):
    final = tmp_path / "study"
    _earlier_result(final)
    with pytest.raises(RuntimeError):
        with ResultsFolder(final, overwrite=True) as folder:
            (folder.path / "new.txt").write_text("new")
            raise RuntimeError("fails half way")
    assert _leftovers(final) == ["old.csv", "provenance.json", "summary.json"]  # survives a failed run
    with ResultsFolder(final, overwrite=True) as folder:
        (folder.path / "new.txt").write_text("new")
        assert (final / "old.csv").exists()
    assert _leftovers(final) == ["new.txt"]
    assert _leftovers(tmp_path) == ["study"]


def test_folder_of_someone_elses_files_is_never_replaced(tmp_path):
    """Even with overwrite and even when the target appears while the run writes: the results are kept aside."""
    from aerostab.out_dir import OutChangedError

    final = tmp_path / "study"
    with pytest.raises(OutChangedError):
        with ResultsFolder(final, overwrite=True) as folder:
            (folder.path / "summary.json").write_text("{}")
            final.mkdir()
            (final / "thesis.tex").write_text("mine")
    assert (final / "thesis.tex").read_text() == "mine"
    kept = [p for p in tmp_path.iterdir() if p.name.startswith("study.new-")]
    assert len(kept) == 1 and (kept[0] / "summary.json").exists()


def test_table_round_trip(tmp_path):
    columns = {
        "t_s": np.array([0.0, 0.5, 1.0]),
        "alpha_deg": np.array([15.0, np.nan, 1.0 / 3.0]),
        "failed": np.array([True, False, True]),
        "case": np.array(["a, b=1", "2", "c"], dtype=object),
    }
    path = write_table(tmp_path / "t.csv", columns)
    assert path.read_text().splitlines()[0] == "t_s,alpha_deg,failed,case"
    back = read_table(path)
    np.testing.assert_allclose(back["t_s"], columns["t_s"])
    np.testing.assert_allclose(back["alpha_deg"], columns["alpha_deg"], rtol=1e-11)
    assert back["failed"].tolist() == [True, False, True]
    assert back["case"].tolist() == ["a, b=1", "2", "c"]  # labels stay strings


def test_table_columns_must_match(tmp_path):
    with pytest.raises(ValueError, match="differ in length"):
        write_table(tmp_path / "t.csv", {"a": [1, 2], "b": [1]})


def test_json_has_no_nan(tmp_path):
    value = {"a": np.float64(np.nan), "b": np.arange(2), "c": [np.inf, 1.5], "d": np.bool_(True)}
    assert jsonable(value) == {"a": None, "b": [0, 1], "c": [None, 1.5], "d": True}
    write_json(tmp_path / "x.json", value)
    assert json.loads((tmp_path / "x.json").read_text()) == {"a": None, "b": [0, 1], "c": [None, 1.5], "d": True}


def test_yaml_round_trip(tmp_path):
    mapping = {"name": "x", "description": "two\nlines\n", "size_m": [0.3, 0.1, 0.1], "m": [[1, 0], [0, 1]]}
    path = write_yaml(tmp_path / "s.yaml", mapping, header="resolved\nstudy")
    text = path.read_text()
    assert text.startswith("# resolved\n# study\n")
    assert "size_m: [0.3, 0.1, 0.1]" in text
    assert parse_yaml(text) == mapping
