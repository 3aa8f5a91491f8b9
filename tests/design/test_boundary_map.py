"""The boundary map's points as chunk tasks (aerostab/design/boundary_map.py): the probabilities in the
grid's order whatever the points per task, and the design problem's α_max bit for bit on 1 and 2 CPU
devices at the driver's chunk size (what a worker with its own device count computes on ``--cluster``)."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from aerostab.design.boundary_map import BoundaryMapJob, boundary_map_probabilities
from aerostab.design.problem import DesignProblem
from aerostab.design.requirement import exact_probability
from aerostab.simulate import Integrator
from aerostab.study import load_study
from aerostab.study.build import build_model, build_tip_off

STUDY = {
    "name": "map",
    "kind": "alpha_max_cdf",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 380},
    "environment": {"atmosphere": "gost4401-81", "corotation": False, "torques": ["aerodynamic"]},
    "initial": {"alpha0_deg": 0.0, "rates": {"law": "normal", "three_sigma_deg_s": {"x": 0, "y": 0.15, "z": 0.15}}},
    "simulation": {"horizon_s": 1200, "step_s": 10.0},
    "montecarlo": {"realisations": 64, "seed": 3},
}
KEYS = ("spacecraft.cp_offset_m", "spacecraft.transverse_inertia_kg_m2")
VALUES = np.array([[0.01, 0.008], [0.05, 0.03], [0.14, 0.008]])


def _job(chunk_size):
    study = load_study(STUDY).cases[0].study
    return BoundaryMapJob(
        model=build_model(study),
        tip_off=build_tip_off(study.initial),
        keys=KEYS,
        seed=3,
        realisations=64,
        horizon_s=1200.0,
        integrator=Integrator(10.0),
        problem_chunk_size=32,
        values=VALUES,
        alpha_star_deg=20.0,
        chunk_size=chunk_size,
    )


def test_the_points_come_back_in_the_grids_order_whatever_the_points_per_task():
    one, two = (boundary_map_probabilities(_job(size)) for size in (1, 2))
    study = load_study(STUDY).cases[0].study
    problem = DesignProblem(build_model(study), build_tip_off(study.initial), KEYS, 3, 64, 1200.0, Integrator(10.0), 32)
    expected = []
    for values in VALUES:  # each point evaluated on its own, in order
        evaluation = problem.evaluate(values, jacobian=False)
        expected.append(exact_probability(evaluation.cos_alpha_max, evaluation.failed, 20.0)[0])
    np.testing.assert_array_equal(one, expected)
    np.testing.assert_array_equal(two, expected)
    assert expected[0] < expected[2]  # informative: a larger margin meets α* more often


TWO_DEVICES = """
import sys
sys.path.insert(0, {here!r})
from aerostab.compilation import configure_cpu_backend
configure_cpu_backend(cpu_devices=2)
import jax
jax.config.update("jax_enable_x64", True)
import numpy as np
from test_boundary_map import KEYS, STUDY
from aerostab.design.problem import DesignProblem
from aerostab.simulate import Integrator
from aerostab.study import load_study
from aerostab.study.build import build_model, build_tip_off
assert len(jax.devices()) == 2
study = load_study(STUDY).cases[0].study
problem = DesignProblem(build_model(study), build_tip_off(study.initial), KEYS, 3, 64, 1200.0, Integrator(10.0), 32)
print(np.asarray(problem.evaluate([0.05, 0.012], jacobian=False).cos_alpha_max).tobytes().hex())
"""


@pytest.mark.slow
def test_the_design_problem_gives_the_same_bits_on_two_devices():
    study = load_study(STUDY).cases[0].study
    problem = DesignProblem(build_model(study), build_tip_off(study.initial), KEYS, 3, 64, 1200.0, Integrator(10.0), 32)
    here = np.asarray(problem.evaluate([0.05, 0.012], jacobian=False).cos_alpha_max)
    env = dict(os.environ, JAX_ENABLE_X64="1")
    env.pop("JAX_NUM_CPU_DEVICES", None)
    script = TWO_DEVICES.format(here=os.path.dirname(__file__))
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(script)], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.strip().splitlines()[-1] == here.tobytes().hex()
