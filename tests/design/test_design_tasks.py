"""The design problem's work as chunk tasks of an executor (``--cluster``): an evaluation's chunks
(DesignChunkJob) and the boundary map's points (aerostab/design/boundary_map.py) give the in-process
arrays in their order, and the design problem's α_max is bit for bit the same on 1 and 2 CPU devices
at the driver's chunk size (what a worker with its own device count computes)."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from recording_executor import RecordingExecutor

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


def _problem():
    study = load_study(STUDY).cases[0].study
    return DesignProblem(build_model(study), build_tip_off(study.initial), KEYS, 3, 64, 1200.0, Integrator(10.0), 32)


def test_the_points_come_back_in_the_grids_order_whatever_the_points_per_task():
    one, two = (boundary_map_probabilities(BoundaryMapJob(_problem(), VALUES, 20.0, size)) for size in (1, 2))
    problem = _problem()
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
from test_design_tasks import KEYS, STUDY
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
    here = np.asarray(_problem().evaluate([0.05, 0.012], jacobian=False).cos_alpha_max)
    env = dict(os.environ, JAX_ENABLE_X64="1")
    env.pop("JAX_NUM_CPU_DEVICES", None)
    script = TWO_DEVICES.format(here=os.path.dirname(__file__))
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(script)], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.strip().splitlines()[-1] == here.tobytes().hex()


def test_an_evaluation_as_tasks_gives_the_in_process_values_and_jacobian():
    """The model, keys and lanes of tests/design/test_design_gradients.py (its compiled program), two chunks."""
    import pickle

    from test_design_gradients import KEYS as GRADIENT_KEYS
    from test_design_gradients import STUDY as GRADIENT_STUDY
    from test_design_gradients import VALUES as GRADIENT_VALUES

    from aerostab.study.build import build_integrator

    study = load_study(GRADIENT_STUDY).cases[0].study
    model, tip_off, integrator = build_model(study), build_tip_off(study.initial), build_integrator(study.simulation)
    arguments = (model, tip_off, GRADIENT_KEYS, 7, 512, 1200.0, integrator, 256)
    here, executor = DesignProblem(*arguments), RecordingExecutor()
    there = DesignProblem(*arguments, executor=executor)
    expected, got = (p.evaluate(GRADIENT_VALUES) for p in (here, there))  # (without the Jacobian: the map's test)
    assert got.cos_alpha_max.tobytes() == expected.cos_alpha_max.tobytes()
    assert np.array_equal(got.failed, expected.failed)
    assert got.jacobian.tobytes() == expected.jacobian.tobytes()
    assert np.all(np.isfinite(got.jacobian)) and np.any(got.jacobian != 0)
    assert executor.chunks == 2  # 512 realisations in chunks of 256
    assert there.realisation_orbits_simulated == here.realisation_orbits_simulated
    job = pickle.loads(pickle.dumps(executor.jobs[0]))  # what a worker unpickles: the problem rebuilt
    assert sorted(job.output_fields()) == ["cos_alpha_max", "failed", "jacobian"]
    assert job.problem is not there and job.problem.executor is None and job.chunk_size == 256
    assert job.problem.chunk_outputs(GRADIENT_VALUES, here._order[:256], True)["jacobian"].tobytes() == (
        expected.jacobian[here._order[:256]].tobytes()
    )
