"""Kind ``alpha_max_cdf`` end to end (small ensemble): summary keys, samples, law (11) recomputed with numpy."""

import copy
import json
import math
import time

import numpy as np
import pytest

import aerostab
from aerostab.results import read_table
from aerostab.study import StudyError, load_study

MU, RE = 3.986004418e14, 6371.0e3
RHO0, H0, HS = 4.0e-12, 380e3, 55e3
ATMOSPHERE = {"model": "exponential", "rho0_kg_m3": RHO0, "h0_km": H0 / 1e3, "scale_height_km": HS / 1e3}
N = 64

STUDY = {
    "name": "test-alpha-max-cdf",
    "kind": "alpha_max_cdf",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 330},
    "environment": {"atmosphere": ATMOSPHERE, "corotation": False},
    "initial": {"alpha0_deg": 15, "rates": {"law": "normal", "three_sigma_deg_s": {"x": 0.5, "y": 2.5, "z": 2.5}}},
    "simulation": {"horizon_s": 600, "step_s": 4.0},
    "montecarlo": {"realisations": N, "seed": 3, "chunk_size": 32},
    "analytic": {"law": "rayleigh", "alpha_star_deg": 30},
    "sweep": {"initial.rates.three_sigma_deg_s.x": [0.5, 2.5]},
}


def law11_cdf(alpha_max, sigma_deg_s, alpha0_deg=15.0, altitude_km=330.0):
    """(11) for SamSat-QB50 (Δx = 0.055 m, c0 = 2.2, S = 0.01 m², J = (0.0033, 0.012, 0.012), k_s = 3)."""
    h = altitude_km * 1e3
    q = 0.5 * RHO0 * np.exp(-(h - H0) / HS) * MU / (RE + h)
    m0 = -0.055 * 2.2 * 0.01 * q / 0.012
    a = m0 * (4 / (3 * np.pi) + 32 * 3 / (3 * np.pi**2))
    c = 3 * (0.012 - 0.0033) * (MU / (RE + h) ** 3) / (2 * 0.012)
    x, x0 = np.cos(alpha_max), np.cos(np.radians(alpha0_deg))
    sigma = np.radians(sigma_deg_s)
    # 0 below α0 (no swing there); U increases from α0 to π here (|a| >> c), so no barrier inside
    return np.where(x <= x0, 1 - np.exp((-a * (x - x0) - c * (x**2 - x0**2)) / sigma**2), 0.0)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("amc") / "out")


def test_summary_keys_and_law(run):
    summary = json.loads((run.out_dir / "summary.json").read_text())
    assert summary["kind"] == "alpha_max_cdf" and len(summary["cases"]) == 2
    for case in summary["cases"]:
        assert isinstance(case["label"], str)
        assert case["realisations"] == N and case["failed"] == 0
        assert case["analytic_law"] == "rayleigh"
        quantiles = [case["alpha_max_deg_quantiles"][p] for p in ("0.5", "0.9", "0.95", "0.99")]
        assert all(isinstance(q, float) for q in quantiles)
        assert quantiles == sorted(quantiles) and 15.0 <= quantiles[0] <= 180.0
        assert 0.0 <= case["ks_distance"] <= 1.0
        assert 0.0 <= case["tumbling_fraction"] <= 1.0
        expected = 1.0 - law11_cdf(np.pi, 2.5 / 3)
        assert 0.0 < expected < 1.0
        assert case["analytic_tumbling_fraction"] == pytest.approx(expected, rel=1e-9)
        below = case["p_below"]
        assert below["alpha_deg"] == 30.0
        assert below["ci_low"] <= below["p"] <= below["ci_high"]


def test_samples_and_tables(run):
    with np.load(run.out_dir / "samples.npz") as samples:
        alpha, rates, labels = samples["alpha_max_deg"], samples["initial_rates_deg_s"], samples["case_labels"]
    assert alpha.shape == (2, N) and rates.shape == (2, N, 3) and labels.shape == (2,)
    assert np.all((alpha >= 15.0 - 1e-6) & (alpha <= 180.0))
    # the roll rate is the swept key: its spread follows 3σ_x
    assert np.std(rates[0, :, 0]) < np.std(rates[1, :, 0])
    summary = json.loads((run.out_dir / "summary.json").read_text())
    for index, case in enumerate(summary["cases"]):
        assert case["p_below"]["p"] == pytest.approx(np.mean(alpha[index] <= 30.0))
    cases = read_table(run.out_dir / "alpha_max_cdf_cases.csv")
    assert len(cases["label"]) == 2
    curves = read_table(run.out_dir / "alpha_max_cdf_curves.csv")
    rows = curves["label"] == cases["label"][0]
    np.testing.assert_allclose(
        curves["analytic_cdf"][rows], law11_cdf(np.radians(curves["alpha_deg"][rows]), 2.5 / 3), atol=1e-12
    )
    assert np.all(curves["dkw_low"] <= curves["empirical_cdf"]) and np.all(
        curves["empirical_cdf"] <= curves["dkw_high"]
    )
    assert (run.out_dir / "alpha_max_cdf.png").stat().st_size > 0


def test_bad_realisations_is_a_dotted_key_error():
    study = copy.deepcopy(STUDY)
    study["montecarlo"]["realisations"] = 0
    with pytest.raises(StudyError) as error:
        load_study(study)
    assert any(issue.startswith("montecarlo.realisations:") for issue in error.value.issues)


def test_law11_needs_equal_transverse_sigmas():
    study = copy.deepcopy(STUDY)
    study["initial"]["rates"]["three_sigma_deg_s"]["z"] = 1.0
    with pytest.raises(StudyError) as error:
        load_study(study)
    assert any(issue.startswith("initial.rates.three_sigma_deg_s.z:") for issue in error.value.issues)
    assert math.isfinite(law11_cdf(1.0, 1.0))


def test_planar_work_is_the_integral_of_moment_1():
    from scipy.integrate import quad

    from aerostab.study.kinds.alpha_max_cdf import half_normal_cdf, planar_work

    m0, k_s, alpha0 = -1e-4, 3.0, np.radians(15.0)
    for upper in (0.1, 1.0, 2.0, 3.0, np.pi):
        expected = -quad(
            lambda a: m0 * (abs(np.cos(a)) + k_s * np.sin(a)) * np.sin(a), alpha0, upper, points=[np.pi / 2]
        )[0]
        assert float(planar_work(upper, m0, k_s, alpha0)) == pytest.approx(max(expected, 0.0), rel=1e-10, abs=1e-16)
    sigma = 1e-2
    alpha = np.radians([10.0, 60.0, 180.0])
    rate = np.sqrt(2 * planar_work(alpha, m0, k_s, alpha0))
    expected = np.array([math.erf(r / (sigma * math.sqrt(2))) for r in rate])
    np.testing.assert_allclose(half_normal_cdf(alpha, m0=m0, k_s=k_s, alpha0=alpha0, sigma=sigma), expected, rtol=1e-12)


def test_planar_law_needs_pitch_rate_and_aerodynamic_torque_only():
    study = copy.deepcopy(STUDY)
    del study["sweep"]
    study["analytic"]["law"] = "half_normal"
    with pytest.raises(StudyError) as error:
        load_study(study)
    paths = {issue.split(":")[0] for issue in error.value.issues}
    assert {"initial.rates.three_sigma_deg_s.x", "initial.rates.three_sigma_deg_s.y", "environment.torques"} <= paths


RESUME_STUDY = {
    **{key: STUDY[key] for key in ("kind", "spacecraft", "orbit", "environment", "initial", "analytic")},
    "name": "test-alpha-max-cdf-resume",
    "simulation": {"horizon_s": 300, "step_s": 4.0},
    "montecarlo": {"realisations": 96, "seed": 5, "chunk_size": 16},
}


def test_interrupt_and_resume_gives_the_uninterrupted_samples(tmp_path, monkeypatch):
    from aerostab.montecarlo import ensemble

    reference = aerostab.run_study(RESUME_STUDY, out=tmp_path / "reference" / "out")

    out = tmp_path / "interrupted" / "out"
    checkpoint = out.parent / ".out.checkpoint" / "0"  # RunContext.checkpoint_dir / case index
    run_lanes, calls = ensemble._run_lanes, []

    def interrupt_after_two_chunks(*args, **kwargs):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(1)
        return run_lanes(*args, **kwargs)

    with monkeypatch.context() as patch:
        patch.setattr(ensemble, "_run_lanes", interrupt_after_two_chunks)
        with pytest.raises(KeyboardInterrupt):
            aerostab.run_study(RESUME_STUDY, out=out)
    assert not out.exists()  # no finished results folder
    assert [p.name for p in out.parent.iterdir() if p.name.startswith(".out.partial")] == []
    assert sorted(p.name for p in checkpoint.iterdir()) == ["chunk_0_16.npz", "chunk_16_32.npz", "manifest.json"]

    calls.clear()

    def count_chunks(*args, **kwargs):
        calls.append(1)
        return run_lanes(*args, **kwargs)

    with monkeypatch.context() as patch:
        patch.setattr(ensemble, "_run_lanes", count_chunks)
        resumed = aerostab.run_study(RESUME_STUDY, out=out, resume=True)
    assert len(calls) == 4  # 6 chunks of 16: the 2 checkpointed ones were loaded, not recomputed
    assert resumed.out_dir == out.absolute() and (out / "summary.json").exists()
    assert not checkpoint.parent.exists()  # removed once the folder is complete
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["resume"] is True
    with np.load(reference.out_dir / "samples.npz") as a, np.load(out / "samples.npz") as b:
        assert a["alpha_max_deg"].shape == (1, 96)
        assert a["alpha_max_deg"].tobytes() == b["alpha_max_deg"].tobytes()  # bit for bit
        assert a["initial_rates_deg_s"].tobytes() == b["initial_rates_deg_s"].tobytes()


def test_samples_are_the_ensemble_held_in_memory(run):
    """samples.npz, written window by window from the chunk store, against each case's ensemble run
    again with the in-memory driver (run_ensemble), realisation by realisation, bit for bit."""
    from aerostab.montecarlo.driver import run_ensemble
    from aerostab.study.build import build_integrator, build_model, build_tip_off

    with np.load(run.out_dir / "samples.npz") as samples:
        saved = {name: samples[name] for name in samples.files}
    for index, case in enumerate(load_study(STUDY).cases):
        study = case.study
        result = run_ensemble(
            build_model(study),
            build_tip_off(study.initial),
            study.montecarlo.seed,
            study.montecarlo.realisations,
            study.simulation.horizon_s,
            build_integrator(study.simulation),
            chunk_size=study.montecarlo.chunk_size,
            progress=False,
        )
        np.testing.assert_array_equal(saved["alpha_max_deg"][index], np.rad2deg(result.alpha_max_rad), strict=True)
        rates = np.rad2deg(result.initial_rates_rad_s)
        np.testing.assert_array_equal(saved["initial_rates_deg_s"][index], rates, strict=True)
        np.testing.assert_array_equal(saved["failed"][index], result.failed, strict=True)
    for name, values in saved.items():  # StudyRun.arrays reads the same file
        np.testing.assert_array_equal(run.arrays[name], values, strict=True)


def test_cases_of_different_sizes_are_padded(tmp_path):
    study = {**STUDY, "name": "test-alpha-max-cdf-sizes", "sweep": {"montecarlo.realisations": [40, 24]}}
    sized = aerostab.run_study(study, out=tmp_path / "out")
    alpha, rates, failed = (sized.arrays[name] for name in ("alpha_max_deg", "initial_rates_deg_s", "failed"))
    assert alpha.shape == (2, 40) and rates.shape == (2, 40, 3) and failed.shape == (2, 40)
    assert np.all(np.isfinite(alpha[0])) and np.all(np.isfinite(alpha[1, :24])) and np.all(np.isnan(alpha[1, 24:]))
    assert np.all(np.isnan(rates[1, 24:])) and not failed.any()
    # realisation i of a case is the same whatever the ensemble size (its own key)
    np.testing.assert_array_equal(alpha[1, :24], alpha[0, :24], strict=True)


class _TwoAtOnce:
    """An executor that takes two ensembles at once (as a Dask cluster does), computing in this process."""

    concurrent_runs = 2

    def __init__(self):
        from aerostab.montecarlo.ensemble import InProcess, realisation_mesh

        self.in_process, self.threads = InProcess(realisation_mesh()), set()

    def map_chunks(self, job, chunks):
        import threading

        self.threads.add(threading.current_thread().name)
        yield from self.in_process.map_chunks(job, chunks)


def test_cases_at_once_give_the_samples_of_one_after_the_other(run, tmp_path):
    executor = _TwoAtOnce()
    together = aerostab.run_study(STUDY, out=tmp_path / "out", executor=executor)
    assert len(executor.threads) == 2  # each case from its own driver thread
    with np.load(run.out_dir / "samples.npz") as a, np.load(together.out_dir / "samples.npz") as b:
        for name in a.files:
            np.testing.assert_array_equal(b[name], a[name], strict=True)


def test_a_failing_case_stops_the_other_and_writes_nothing(tmp_path, monkeypatch):
    from aerostab.montecarlo import ensemble

    run_lanes, calls = ensemble._run_lanes, []

    def fail_on_the_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("a chunk failed")
        time.sleep(0.1)  # chunks that take a while, as real ones do: the failure is seen between them
        return run_lanes(*args, **kwargs)

    monkeypatch.setattr(ensemble, "_run_lanes", fail_on_the_third)
    study = {**STUDY, "montecarlo": {**STUDY["montecarlo"], "realisations": 256}}  # 8 chunks per case
    with pytest.raises(RuntimeError, match="a chunk failed"):
        aerostab.run_study(study, out=tmp_path / "out", executor=_TwoAtOnce())
    assert not (tmp_path / "out").exists()
    # the other case stopped after its chunk in flight (and at most one it had begun): not all 16
    assert len(calls) <= 5
