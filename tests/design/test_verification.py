"""The verification Monte Carlo of a design: its chunks go to the given executor (``--cluster``), with the
bits of the in-process run, and its probability is the plain count of α_max < α* with its interval."""

import numpy as np
from recording_executor import RecordingExecutor

from aerostab.design.verification import verify_design
from aerostab.montecarlo.statistics import clopper_pearson
from aerostab.simulate import Integrator
from aerostab.study import load_study
from aerostab.study.build import build_model, build_tip_off

STUDY = {
    "name": "verification",
    "kind": "alpha_max_cdf",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 330},
    "environment": {"atmosphere": "gost4401-81", "corotation": False, "torques": ["aerodynamic"]},
    "initial": {"alpha0_deg": 15, "rates": {"law": "normal", "three_sigma_deg_s": {"x": 0.5, "y": 2.5, "z": 2.5}}},
    "simulation": {"horizon_s": 600, "step_s": 4.0},
    "montecarlo": {"realisations": 64, "seed": 3, "chunk_size": 32},
}


def test_the_verification_runs_on_the_executor_with_the_same_bits():
    study = load_study(STUDY).cases[0].study
    model, tip_off = build_model(study), build_tip_off(study.initial)
    options = dict(
        alpha_star_deg=60.0, p_star=0.5, horizon_s=600.0, integrator=Integrator(4.0), realisations=64, seed=9
    )
    here = verify_design(model, tip_off, ("spacecraft.cp_offset_m",), (0.055,), **options)
    executor = RecordingExecutor()
    there = verify_design(model, tip_off, ("spacecraft.cp_offset_m",), (0.055,), executor=executor, **options)
    assert executor.chunks >= 1
    here.pop("wall_time_s"), there.pop("wall_time_s")
    assert here == there
    k = round(here["probability"] * 64)
    assert 0 < k < 64  # the count is informative at this α*
    assert (here["ci_low"], here["ci_high"]) == clopper_pearson(k, 64)
    assert np.isfinite(here["alpha_max_deg_q95"])
