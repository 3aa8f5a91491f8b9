"""The paper's B-dot table beside ours: which of our cases each row takes, and how the Markdown shows it."""

from aerostab.study.kinds.bdot import recommended_cyclograms
from aerostab.study.kinds.bdot_paper import PAPER_TABLE, paper_comparison, paper_comparison_markdown


def _entry(rate, measure, control, median, q05=None, q95=None, spun_up=False):
    return dict(
        label=f"{rate}-{measure}-{control}",
        omega0_deg_s=rate,
        dt_measure_s=measure,
        dt_control_s=control,
        damping_time_s=median,
        damping_time_s_quantiles={"0.05": q05, "0.5": median, "0.95": q95},
        damped_fraction=1.0,
        spun_up=spun_up,
        failed=0,
        realisations=30,
    )


def test_each_row_takes_the_paper_s_cyclogram_and_our_fastest():
    entries = [
        _entry(90.0, 1.5, 1.0, 30000.0, 25000.0, 41000.0),  # the paper's cyclogram at 90 °/s
        _entry(90.0, 1.0, 1.0, 20000.0, 15000.0, None),  # faster: our recommendation, its 95 % beyond the horizon
        _entry(90.0, 3.0, 5.0, 10000.0, spun_up=True),  # fastest but spins up: never recommended
        _entry(10.0, 0.5, 0.5, 2500.0, 2000.0, 2600.0),  # the paper's (3 s, 4 s) was not run at 10 °/s
    ]
    rows = paper_comparison(entries, recommended_cyclograms(entries))
    assert [row["omega0_deg_s"] for row in rows] == [10.0, 90.0]  # only the rates the study ran
    ten, ninety = rows
    assert ten["paper"] == {"dt_measure_s": 3.0, "dt_control_s": 4.0, "damping_time_s": [2000.0, 3000.0]}
    assert ten["ours_at_paper_cyclogram"] is None
    assert ninety["ours_at_paper_cyclogram"]["damping_time_s"] == 30000.0
    assert ninety["ours_recommended"]["label"] == "90.0-1.0-1.0"
    text = paper_comparison_markdown(rows)
    row_90 = "| 90 | 1.5 s, 1 s | 23000–47000 | 30000 (25000–41000) | 1 s, 1 s | 20000 (15000–beyond the horizon) |"
    assert row_90 in text
    assert "| 10 | 3 s, 4 s | 2000–3000 | not run | 0.5 s, 0.5 s | 2500 (2000–2600) |" in text


def test_the_paper_s_table_has_five_cyclograms_over_nine_rates():
    assert sorted(PAPER_TABLE) == [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0]
    cyclograms = {cyclogram for cyclogram, _ in PAPER_TABLE.values()}
    assert cyclograms == {(1.5, 1.0), (2.0, 1.5), (2.0, 2.0), (2.0, 3.0), (3.0, 4.0)}
    assert all(low < high for _, (low, high) in PAPER_TABLE.values())


def test_no_comparison_when_other_keys_vary_too():
    """Two cases at the paper's cyclogram at 90 °/s (e.g. two dipole limits): no row stands for "ours"."""
    entries = [_entry(90.0, 1.5, 1.0, 30000.0), {**_entry(90.0, 1.5, 1.0, 20000.0), "label": "other limit"}]
    assert paper_comparison(entries, recommended_cyclograms(entries)) == []
    assert paper_comparison_markdown([]) == ""
