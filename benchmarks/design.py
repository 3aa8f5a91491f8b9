"""Design optimisation: the gradient method against a grid and CMA-ES on the same function (issue: design).

Problem ("the worked example with two variables"): ``samsat-qb50`` on a circular 380 km orbit,
inclination 51.6°, GOST 4401-81 atmosphere, atmosphere at rest (no corotation), aerodynamic +
gravity-gradient torques, α0 = 0, Rayleigh tip-off σ = 0.05 °/s relative to the orbital frame,
horizon 5400 s, RK4 with h = 10 s landing on face crossings. Variables ``spacecraft.cp_offset_m``
Δx ∈ [0.005, 0.14] m and ``spacecraft.transverse_inertia_kg_m2`` J_n ∈ [0.008, 0.03] kg m²;
minimise Δx subject to P(α_max < 20°) ≥ 0.95.

The function every method optimises is the same: the smoothed requirement P_τ
(:func:`aerostab.design.requirement.smoothed_probability`) at τ = 0.5° (the optimiser's final
temperature) on the same common random numbers (seed 1, n realisations), constraint
``P_τ ≥ p_target = target_probability(0.95, n, 2)``, objective Δx, inside the bounds.

Reference optimum (not counted): J_n* = 0.008 (the lower bound; checked: dP_τ/dJ_n < 0 there and
P_τ(Δx*, J_n) < p_target for J_n a little above it) and Δx* the root of P_τ(Δx, 0.008) = p_target
(Brent, relative tolerance 1e-7).

Methods, each on a fresh :class:`aerostab.design.problem.DesignProblem` (so its
``realisation_orbits_simulated`` counts that method only), after one warm-up evaluation of the
same compiled program on a throw-away problem (compilation is not in the counted wall time):

1. ``gradient``: :func:`aerostab.design.optimiser.optimise` as-is (default settings), from the
   study values (0.055, 0.012). Each evaluation runs forward mode with k = 2 tangents per lane;
   the tangent work is reported separately (tangent lane-orbits = k × realisation-orbits).
2. ``grid (bisection per J_n)``: for each of 9 J_n values evenly spaced over the bounds, the
   upper Δx bound is evaluated (infeasible → no design at this J_n), then the lower one, then
   Δx is bisected on the feasibility of P_τ until ``hi − lo ≤ 1 % · lo`` (the feasible end is then
   within 1 % of that J_n's boundary); the cheapest feasible end wins. Primal evaluations only.
   ``grid (bisection, branch and bound)``: the same with the J_n in ascending order, and a J_n
   abandoned as soon as its bracket's infeasible end reaches the best Δx found (nothing there can
   be cheaper). It profits from the optimum lying on the first J_n tried.
3. ``grid (coarse-to-fine 9×9)``: 9 × 9 points over the box, the cheapest feasible point, the box
   shrunk by 4 around it (shifted into the bounds), repeated until the box is ≤ 1 % of the best
   point in each variable; points already evaluated are not evaluated again.
4. ``cma-es``: :class:`cma.CMAEvolutionStrategy` on u ∈ [0, 1]² (the variables scaled by their
   bounds, cma's bound handling), objective ``u_Δx + PENALTY · max(0, p_target − P_τ)``, σ0 = 0.2,
   same start, seeded; stopped when its best feasible design is within 1 % of the reference or
   after the evaluation budget.

"Feasible" when tracking the best design of a method is ``P_τ ≥ p_target − 5e-4`` (the optimiser's
``tolerance_probability``, the same slack for every method; strict counts are reported too).
"Reached 1 %": ``|Δx − Δx*|/Δx* ≤ 1 %`` and ``|J_n − J_n*|/J_n* ≤ 1 %`` for the design returned.

Also measured: the warm wall time of one evaluation, primal against forward mode (what the
tangents cost in time, since realisation-orbits count primal lanes only); the gradient of
Σ cos α_max over one chunk of realisations in forward mode (the DesignProblem path: ``jax.jvp``
through the ``while_loop``) and in reverse mode (``jax.grad`` through the fixed-length ``scan``),
warm time per gradient and XLA's memory analysis of both compiled programs, at the full and at
half the horizon; and one whole cold gradient optimisation (a fresh process: imports, build,
compilation, optimisation) with its peak resident memory.

    python benchmarks/design.py                # writes benchmarks/results/design.{json,md} (~10 min)
    python benchmarks/design.py --quick        # n = 2000, chunk of 128 lanes: a few minutes
    python benchmarks/design.py --report-only  # design.md again from design.json
"""

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import jax

from aerostab.compilation import configure_cpu_backend

configure_cpu_backend()
jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from jax.sharding import NamedSharding, PartitionSpec  # noqa: E402
from machine import cpu_name  # noqa: E402  benchmarks/machine.py (a script's folder is on sys.path)
from scipy.optimize import brentq  # noqa: E402

import aerostab  # noqa: E402
from aerostab import compilation  # noqa: E402
from aerostab.design.optimiser import OptimiserSettings, optimise  # noqa: E402
from aerostab.design.problem import DesignProblem, _chunk_sharded, _lane  # noqa: E402
from aerostab.design.requirement import exact_probability, smoothed_probability, target_probability  # noqa: E402
from aerostab.design.variables import VARIABLES  # noqa: E402
from aerostab.montecarlo.ensemble import REALISATION_AXIS, realisation_mesh  # noqa: E402
from aerostab.simulate import Integrator  # noqa: E402
from aerostab.study.build import build_integrator, build_model, build_tip_off  # noqa: E402
from aerostab.study.loader import load_study  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"

STUDY = """
name: design-benchmark
kind: alpha_max_cdf
spacecraft: {preset: samsat-qb50}
orbit: {altitude_km: 380, inclination_deg: 51.6}
environment: {atmosphere: gost4401-81, corotation: false, torques: [aerodynamic, gravity_gradient]}
initial: {alpha0_deg: 0, rates: {law: rayleigh, sigma_deg_s: 0.05}}
simulation: {horizon_s: %(horizon)s, step_s: 10, method: rk4}
analytic: {law: rayleigh, alpha_star_deg: 20}
"""
KEYS = ("spacecraft.cp_offset_m", "spacecraft.transverse_inertia_kg_m2")
LOWER = np.array([0.005, 0.008])
UPPER = np.array([0.14, 0.03])
START = np.array([0.055, 0.012])
WEIGHTS = np.array([1.0, 0.0])
ALPHA_STAR_DEG = 20.0
P_STAR = 0.95
SEED = 1
HORIZON_S = 5400.0
SETTINGS = OptimiserSettings()
TAU_DEG = SETTINGS.temperature_final_deg
SLACK = SETTINGS.tolerance_probability
WITHIN = 0.01
CMA_PENALTY = 100.0
CMA_SIGMA0 = 0.2
CMA_SEED = 1
GRID_POINTS = 9
GRID_SHRINK = 4.0


def build(horizon_s=HORIZON_S):
    """(model, tip_off, integrator) of the worked example, through the study loader."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "study.yaml"
        path.write_text(STUDY % dict(horizon=horizon_s))
        case = load_study(path).cases[0].study
    return build_model(case), build_tip_off(case.initial), build_integrator(case.simulation)


def rss_gib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 2**30


# ---------------------------------------------------------------------------------------------
# the common function and the bookkeeping of a method's evaluations


class Counted:
    """A fresh DesignProblem whose evaluations are recorded with P_τ(τ = 0.5°) of each."""

    def __init__(self, parts, n, p_target, reference, jacobian):
        model, tip, integrator = parts
        self.problem = DesignProblem(model, tip, KEYS, SEED, n, HORIZON_S, integrator)
        self.p_target, self.reference, self.jacobian = p_target, reference, jacobian
        self.records, self.cache = [], {}
        self.first_within = {"slack": None, "strict": None}
        self.best = {"slack": None, "strict": None}
        self.wall_s = 0.0

    def p_tau(self, values):
        """P_τ at ``values`` (cached: a point already evaluated is not evaluated again)."""
        key = tuple(np.round(np.asarray(values, dtype=float), 15))
        if key not in self.cache:
            self.cache[key] = self(values).p
        return self.cache[key]

    def __call__(self, values):
        values = np.asarray(values, dtype=float)
        t0 = time.perf_counter()
        result = self.problem.evaluate(values, jacobian=self.jacobian)
        self.wall_s += time.perf_counter() - t0
        p, _, _ = smoothed_probability(result.cos_alpha_max, None, result.failed, ALPHA_STAR_DEG, TAU_DEG)
        p_hat = exact_probability(result.cos_alpha_max, result.failed, ALPHA_STAR_DEG)[0]
        count = len(self.records) + 1
        self.records.append(dict(evaluation=count, values=values.tolist(), p_tau=p, p_exact=p_hat))
        for rule, slack in (("slack", SLACK), ("strict", 0.0)):
            if p >= self.p_target - slack and (self.best[rule] is None or values[0] < self.best[rule][0]):
                self.best[rule] = values.copy()
                if self.first_within[rule] is None and within(values, self.reference):
                    self.first_within[rule] = count
        result.p = p
        return result

    def summary(self, returned, extra=None):
        ro = self.problem.realisation_orbits_simulated
        k = len(KEYS) if self.jacobian else 0
        returned = np.asarray(returned, dtype=float)
        error = np.abs(returned - self.reference) / self.reference
        out = dict(
            evaluations=len(self.records),
            realisation_orbits=ro,
            tangents_per_lane=k,
            tangent_lane_orbits=k * ro,
            wall_time_s=self.wall_s,
            wall_time_per_evaluation_s=self.wall_s / max(len(self.records), 1),
            returned_design=returned.tolist(),
            returned_p_tau=self.p_at_returned(returned),
            relative_error=error.tolist(),
            reached_1pct=bool(np.all(error <= WITHIN)),
            first_evaluation_best_feasible_within_1pct=self.first_within["slack"],
            first_evaluation_best_feasible_within_1pct_strict=self.first_within["strict"],
            best_feasible_design=None if self.best["slack"] is None else self.best["slack"].tolist(),
            best_strictly_feasible_design=None if self.best["strict"] is None else self.best["strict"].tolist(),
            trace=self.records,
        )
        out.update(extra or {})
        return out

    def p_at_returned(self, returned):
        for record in reversed(self.records):
            if np.allclose(record["values"], returned, rtol=0, atol=1e-15):
                return record["p_tau"]
        return None


class LoadSampler:
    """The 1-minute load average every ``interval_s`` in a background thread (a shared machine shows here)."""

    def __init__(self, interval_s=10.0):
        import threading

        self.samples, self._stop = [], threading.Event()
        self._thread = threading.Thread(target=self._run, args=(interval_s,), daemon=True)
        self._t0 = time.perf_counter()
        self._thread.start()

    def _run(self, interval_s):
        while not self._stop.wait(interval_s):
            self.samples.append((round(time.perf_counter() - self._t0, 1), os.getloadavg()[0]))

    def stop(self):
        self._stop.set()
        loads = [load for _, load in self.samples] or [os.getloadavg()[0]]
        return dict(min=min(loads), mean=float(np.mean(loads)), max=max(loads), samples=self.samples)


def within(values, reference):
    return bool(np.all(np.abs(np.asarray(values) - reference) / reference <= WITHIN))


def warm_up(parts, n, jacobian):
    """One evaluation on a throw-away problem: compiles the program the counted problems reuse."""
    model, tip, integrator = parts
    t0 = time.perf_counter()
    DesignProblem(model, tip, KEYS, SEED, n, HORIZON_S, integrator).evaluate(START, jacobian=jacobian)
    return time.perf_counter() - t0


def evaluation_cost(parts, n, repeats=2):
    """Warm wall time of one evaluation at the start design: primal only, and with the 2 forward-mode tangents."""
    model, tip, integrator = parts
    problem = DesignProblem(model, tip, KEYS, SEED, n, HORIZON_S, integrator)
    out = {}
    for label, jacobian in (("primal", False), ("forward mode", True)):
        out[label] = float(np.median([problem.evaluate(START, jacobian=jacobian).wall_time_s for _ in range(repeats)]))
    out["ratio"] = out["forward mode"] / out["primal"]
    return out


# ---------------------------------------------------------------------------------------------
# reference optimum


def reference_optimum(parts, n, p_target):
    model, tip, integrator = parts
    problem = DesignProblem(model, tip, KEYS, SEED, n, HORIZON_S, integrator)
    evaluations = []

    def p_tau(dx, jn):
        r = problem.evaluate([dx, jn], jacobian=False)
        p = smoothed_probability(r.cos_alpha_max, None, r.failed, ALPHA_STAR_DEG, TAU_DEG)[0]
        evaluations.append(dict(values=[dx, jn], p_tau=p))
        return p

    jn = LOWER[1]
    t0 = time.perf_counter()
    p_hi, p_lo = p_tau(UPPER[0], jn), p_tau(LOWER[0], jn)
    if not (p_lo < p_target < p_hi):
        raise RuntimeError(f"no root on J_n = {jn}: P_τ = {p_lo} … {p_hi}, target {p_target}")
    dx = brentq(lambda x: p_tau(x, jn) - p_target, LOWER[0], UPPER[0], xtol=1e-12, rtol=1e-7)
    # the bound is active: the gradient there, and P_τ just above J_n = 0.008 at Δx*
    r = problem.evaluate([dx, jn], jacobian=True)
    p_ref, grad, effective = smoothed_probability(r.cos_alpha_max, r.jacobian, r.failed, ALPHA_STAR_DEG, TAU_DEG)
    checks = {f"{j:g}": p_tau(dx, j) for j in (jn * 1.01, jn * 1.1, jn * 1.5)}
    return dict(
        design=[dx, jn],
        p_tau=p_ref,
        p_exact=exact_probability(r.cos_alpha_max, r.failed, ALPHA_STAR_DEG)[0],
        gradient_p_tau=grad.tolist(),
        effective_realisations=effective,
        p_tau_above_lower_jn=checks,
        lower_jn_active=bool(grad[1] < 0 and all(p < p_target for p in checks.values())),
        evaluations=len(evaluations) + 1,
        wall_time_s=time.perf_counter() - t0,
    )


# ---------------------------------------------------------------------------------------------
# the methods


def run_gradient(parts, n, p_target, reference):
    counted = Counted(parts, n, p_target, reference, jacobian=True)
    history = []
    result = optimise(
        counted,
        KEYS,
        LOWER,
        UPPER,
        START,
        WEIGHTS,
        ALPHA_STAR_DEG,
        P_STAR,
        n,
        SETTINGS,
        progress=lambda it: history.append(it),
    )
    extra = dict(
        status=result.status,
        message=result.message,
        iterations=result.iterations,
        temperatures_deg=[it.temperature_deg for it in history],
        optimiser_p_smoothed=[it.p_smoothed for it in history],
    )
    print(f"  gradient: {result.message}", flush=True)
    return counted.summary(result.values, extra)


def run_grid_bisection(parts, n, p_target, reference, prune):
    counted = Counted(parts, n, p_target, reference, jacobian=False)
    best = None
    per_jn = []
    for jn in np.linspace(LOWER[1], UPPER[1], GRID_POINTS):
        row = dict(jn=float(jn), evaluations_before=len(counted.records))
        if prune and best is not None and best[0] <= LOWER[0]:
            row["skipped"] = "best design already on the lower Δx bound"
            per_jn.append(row)
            continue
        if counted.p_tau([UPPER[0], jn]) < p_target:
            row["result"] = "infeasible at the upper Δx bound"
            per_jn.append(row)
            continue
        lo, hi = LOWER[0], UPPER[0]
        if counted.p_tau([lo, jn]) >= p_target:
            hi = lo
        else:
            while hi - lo > WITHIN * lo:
                if prune and best is not None and lo >= best[0]:
                    break  # nothing at this J_n can be cheaper than the best design
                mid = 0.5 * (lo + hi)
                if counted.p_tau([mid, jn]) >= p_target:
                    hi = mid
                else:
                    lo = mid
        row.update(bracket=[lo, hi], evaluations_after=len(counted.records))
        per_jn.append(row)
        if best is None or hi < best[0]:
            best = np.array([hi, jn])
    print(f"  grid (bisection, prune = {prune}): {len(counted.records)} evaluations, design {best}", flush=True)
    return counted.summary(best, dict(per_jn=per_jn, branch_and_bound=prune))


def run_grid_coarse_to_fine(parts, n, p_target, reference):
    counted = Counted(parts, n, p_target, reference, jacobian=False)
    lo, hi = LOWER.copy(), UPPER.copy()
    best, levels = None, []
    while True:
        axes = [np.linspace(lo[j], hi[j], GRID_POINTS) for j in range(2)]
        feasible = []
        before = len(counted.records)
        for dx in axes[0]:
            for jn in axes[1]:
                if counted.p_tau([dx, jn]) >= p_target:
                    feasible.append((dx, jn))
        if not feasible:
            raise RuntimeError(f"no feasible point on the grid over {lo} … {hi}")
        best = np.array(min(feasible))  # cheapest Δx, then the smallest J_n
        levels.append(
            dict(box=[lo.tolist(), hi.tolist()], new_evaluations=len(counted.records) - before, best=best.tolist())
        )
        if np.all(hi - lo <= WITHIN * best):
            break
        width = (hi - lo) / GRID_SHRINK
        lo = np.clip(best - width / 2, LOWER, UPPER - width)
        hi = lo + width
    print(f"  grid (coarse-to-fine): {len(counted.records)} evaluations, design {best}", flush=True)
    return counted.summary(best, dict(levels=levels))


def run_cma(parts, n, p_target, reference, budget):
    import cma

    counted = Counted(parts, n, p_target, reference, jacobian=False)
    span = UPPER - LOWER
    u0 = (START - LOWER) / span
    es = cma.CMAEvolutionStrategy(
        u0.tolist(), CMA_SIGMA0, {"bounds": [[0.0, 0.0], [1.0, 1.0]], "seed": CMA_SEED, "verbose": -9}
    )
    stop_reason = None
    while stop_reason is None:
        candidates = es.ask()
        scores = []
        for u in candidates:
            u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
            values = LOWER + u * span
            p = counted.p_tau(values)
            scores.append(float(u[0] + CMA_PENALTY * max(0.0, p_target - p)))
            if counted.first_within["slack"] is not None:
                stop_reason = "best feasible design within 1 % of the reference"
                break
            if len(counted.records) >= budget:
                stop_reason = f"budget of {budget} evaluations"
                break
        if len(scores) < len(candidates):
            break
        es.tell(candidates, scores)
        if es.stop():
            stop_reason = f"cma stop: {dict(es.stop())}"
    returned = counted.best["slack"]
    if returned is None:
        returned = LOWER + np.clip(np.asarray(es.result.xbest), 0, 1) * span
    print(f"  cma-es: {len(counted.records)} evaluations ({stop_reason}), design {returned}", flush=True)
    return counted.summary(
        returned,
        dict(
            stop=stop_reason,
            generations=int(es.countiter),
            popsize=int(es.popsize),
            penalty=CMA_PENALTY,
            sigma0=CMA_SIGMA0,
            seed=CMA_SEED,
        ),
    )


# ---------------------------------------------------------------------------------------------
# forward against reverse mode for one chunk


def forward_reverse(lanes, horizon_s, repeats=3):
    model, tip, integrator = build(horizon_s)
    mesh = realisation_mesh()
    replicated = NamedSharding(mesh, PartitionSpec())
    lane_sharding = NamedSharding(mesh, PartitionSpec(REALISATION_AXIS))
    dynamic, static = eqx.partition((model, tip), eqx.is_array)
    dynamic = jax.device_put(dynamic, replicated)
    seed = jax.device_put(np.asarray(SEED, dtype=np.int64), replicated)
    indices = jax.device_put(np.arange(lanes, dtype=np.int64), lane_sharding)
    values = jax.device_put(START * np.array([VARIABLES[key].to_si for key in KEYS]), replicated)
    forward_integrator = Integrator(step_s=integrator.step_s, method=integrator.method, until_horizon=True)
    scan_integrator = Integrator(step_s=integrator.step_s, method=integrator.method, until_horizon=False)
    options = compilation.compiler_options()
    jit = lambda f: jax.jit(f, **({"compiler_options": options} if options else {}))  # noqa: E731

    def forward(dynamic, seed, indices, values):
        model, tip = eqx.combine(dynamic, static)
        c, dc, failed = _chunk_sharded(
            mesh, model, tip, seed, indices, values, KEYS, horizon_s, forward_integrator, True
        )
        return jnp.sum(jnp.where(failed, 0.0, c)), jnp.sum(jnp.where(failed[:, None], 0.0, dc), axis=0)

    def reverse(dynamic, seed, indices, values):
        def local(dynamic, seed, indices, values):
            model, tip = eqx.combine(dynamic, static)

            def total(theta):
                c, failed = jax.vmap(lambda i: _lane(model, tip, seed, i, theta, KEYS, horizon_s, scan_integrator))(
                    indices
                )
                return jnp.sum(jnp.where(failed, 0.0, c))

            value, grad = jax.value_and_grad(total)(values)
            return value[None], grad[None]

        value, grad = jax.shard_map(
            local,
            mesh=mesh,
            in_specs=(PartitionSpec(), PartitionSpec(), PartitionSpec(REALISATION_AXIS), PartitionSpec()),
            out_specs=(PartitionSpec(REALISATION_AXIS), PartitionSpec(REALISATION_AXIS)),
            check_vma=False,
        )(dynamic, seed, indices, values)
        return jnp.sum(value), jnp.sum(grad, axis=0)

    out = dict(
        lanes=lanes, horizon_s=horizon_s, scan_iterations=scan_integrator.n_steps(horizon_s) + 1, design=START.tolist()
    )
    for name, f in (("forward", forward), ("reverse", reverse)):
        t0 = time.perf_counter()
        compiled = jit(f).lower(dynamic, seed, indices, values).compile()
        compile_s = time.perf_counter() - t0
        memory = compiled.memory_analysis()
        stats = {}
        if memory is not None:
            for field in (
                "temp_size_in_bytes",
                "argument_size_in_bytes",
                "output_size_in_bytes",
                "alias_size_in_bytes",
                "generated_code_size_in_bytes",
            ):
                stats[field] = int(getattr(memory, field, 0) or 0)
            stats["total_bytes"] = (
                stats["temp_size_in_bytes"]
                + stats["argument_size_in_bytes"]
                + stats["output_size_in_bytes"]
                - stats["alias_size_in_bytes"]
            )
        t0 = time.perf_counter()
        value, grad = jax.block_until_ready(compiled(dynamic, seed, indices, values))
        first_s = time.perf_counter() - t0
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(compiled(dynamic, seed, indices, values))
            times.append(time.perf_counter() - t0)
        out[name] = dict(
            compile_s=compile_s,
            first_call_s=first_s,
            warm_s=float(np.median(times)),
            warm_all_s=times,
            memory=stats,
            sum_cos=float(value),
            gradient=np.asarray(grad).tolist(),
        )
        print(
            f"  {name} {lanes} lanes, {horizon_s:g} s: {np.median(times):.2f} s/gradient, compile {compile_s:.1f} s,"
            f" memory {stats.get('total_bytes', 0) / 2**20:.1f} MiB",
            flush=True,
        )
    gf, gr = np.array(out["forward"]["gradient"]), np.array(out["reverse"]["gradient"])
    out["gradient_relative_difference"] = (np.abs(gf - gr) / np.abs(gf)).tolist()
    out["sum_cos_relative_difference"] = abs(out["forward"]["sum_cos"] - out["reverse"]["sum_cos"]) / abs(
        out["forward"]["sum_cos"]
    )
    return out


# ---------------------------------------------------------------------------------------------
# one whole cold optimisation in a fresh process (its own peak memory)


def cold_worker(n):
    t0 = time.perf_counter()
    model, tip, integrator = build()
    problem = DesignProblem(model, tip, KEYS, SEED, n, HORIZON_S, integrator)
    result = optimise(
        lambda v: problem.evaluate(v), KEYS, LOWER, UPPER, START, WEIGHTS, ALPHA_STAR_DEG, P_STAR, n, SETTINGS
    )
    wall = time.perf_counter() - t0
    print(
        json.dumps(
            dict(
                wall_time_s=wall,
                status=result.status,
                iterations=result.iterations,
                design=result.values.tolist(),
                realisation_orbits=problem.realisation_orbits_simulated,
                max_rss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                first_evaluation_s=result.history[0].wall_time_s,
            )
        )
    )


def cold_gradient(n):
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, __file__, "--cold-worker", "--n", str(n)], capture_output=True, text=True, check=True
    )
    process_s = time.perf_counter() - t0
    out = json.loads(done.stdout.strip().splitlines()[-1])
    out["process_wall_time_s"] = process_s
    print(
        f"  cold gradient optimisation: {out['wall_time_s']:.1f} s (process {process_s:.1f} s), "
        f"peak RSS {out['max_rss_bytes'] / 2**30:.2f} GiB",
        flush=True,
    )
    return out


# ---------------------------------------------------------------------------------------------
# report


def fmt_design(values):
    return f"Δx = {values[0]:.5f} m, J_n = {values[1]:.5f} kg m²"


def markdown(report):
    meta, ref = report["meta"], report["reference"]
    lines = [
        f"Design optimisation benchmark, {meta['date']}, {meta['cpu']} ({meta['cores']} cores; JAX {meta['jax']}, "
        f"cma {meta['cma']}, devices {meta['devices']}).",
        "",
        f"Problem: {meta['problem']}. Every method optimises the same function: P_τ at τ = {TAU_DEG}° on the same "
        f"{meta['n']} realisations (seed {SEED}), constraint P_τ ≥ p_target = {report['p_target']:.6f}, minimise Δx. "
        f"Reference optimum (not counted, {ref['evaluations']} evaluations): {fmt_design(ref['design'])} "
        f"(J_n on its lower bound: dP_τ/dJ_n = {ref['gradient_p_tau'][1]:.3g} per kg m², "
        f"P_τ below target for J_n = 1.01, 1.1, 1.5 × 0.008: {'yes' if ref['lower_jn_active'] else 'NO'}).",
        "",
        "Counted per method on a fresh DesignProblem, after an uncounted warm-up evaluation (compilation excluded). "
        "Realisation-orbits = realisations × horizon / orbit period, primal lanes only; the gradient method's "
        f'forward mode carries {len(KEYS)} tangents per lane on top of them (tangent lane-orbits). "Reached 1 %": the '
        'returned design is within 1 % of the reference in both variables; "first ≤ 1 %": the evaluation at which the '
        f"method's best feasible design (P_τ ≥ p_target − {SLACK:g}) first was; strict feasibility in brackets.",
        "",
        "| method | evaluations | realisation-orbits | tangent lane-orbits | wall time [s] | reached 1 % | "
        "first ≤ 1 % (strict) | design returned | P_τ returned |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in report["methods"].items():
        first = row["first_evaluation_best_feasible_within_1pct"]
        strict = row["first_evaluation_best_feasible_within_1pct_strict"]
        p_ret = row["returned_p_tau"]
        lines.append(
            f"| {name} | {row['evaluations']} | {row['realisation_orbits']:.3g} | {row['tangent_lane_orbits']:.3g} | "
            f"{row['wall_time_s']:.1f} | {'yes' if row['reached_1pct'] else 'no'} "
            f"({100 * max(row['relative_error']):.2f} %) | {first or '—'} ({strict or '—'}) | "
            f"{fmt_design(row['returned_design'])} | {'—' if p_ret is None else f'{p_ret:.5f}'} |"
        )
    g = report["methods"]["gradient"]
    lines += [
        "",
        f"Gradient method: {g['message']} (τ schedule {', '.join(f'{t:.2f}' for t in g['temperatures_deg'])}°). "
        "Grid (bisection per J_n): 9 J_n values over the bounds, at each the Δx bounds then bisection on the "
        "feasibility of P_τ until hi − lo ≤ 1 % · lo, the cheapest feasible end returned; with branch and bound the "
        "J_n ascend and a J_n is dropped once its infeasible end reaches the best Δx found (it gains from the "
        "optimum being on the first J_n tried). Grid (coarse-to-fine): 9 × 9 points over the box, the box shrunk 4× "
        "around the cheapest feasible point until it is ≤ 1 % of that point in each variable, no point evaluated "
        "twice. "
        f"CMA-ES: penalty {CMA_PENALTY:g} on max(0, p_target − P_τ), σ0 = {CMA_SIGMA0}, seed {CMA_SEED}, "
        f"population {report['methods']['cma-es']['popsize']}, stopped on: {report['methods']['cma-es']['stop']}.",
        f"One evaluation of the {meta['n']} realisations at the start design, warm: primal "
        f"{report['evaluation_cost_s']['primal']:.2f} s, forward mode with {len(KEYS)} tangents "
        f"{report['evaluation_cost_s']['forward mode']:.2f} s ({report['evaluation_cost_s']['ratio']:.1f}×). "
        "Warm-up (compilation) times, not counted: "
        + ", ".join(f"{k} {v:.1f} s" for k, v in report["warm_up_s"].items())
        + ".",
        "",
    ]
    fr = report.get("forward_reverse")
    if fr:
        lines += [
            f"Gradient of Σ cos α_max over one chunk of {fr[0]['lanes']} realisations at the study design "
            "(both sharded over the CPU devices; memory = XLA's memory analysis of the compiled program, "
            "temp + arguments + outputs − aliased, per device):",
            "",
            "| horizon [s] | mode | scan iterations | warm time per gradient [s] | compile [s] | temp memory [MiB] | "
            "total memory [MiB] | gradient | relative difference |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for case in fr:
            for mode, label in (
                ("forward", "forward (jvp, while_loop, 2 tangents)"),
                ("reverse", "reverse (grad, fixed-length scan)"),
            ):
                m = case[mode]
                mem = m["memory"]
                diff = ", ".join(f"{d:.1e}" for d in case["gradient_relative_difference"]) if mode == "reverse" else ""
                lines.append(
                    f"| {case['horizon_s']:g} | {label} | {case['scan_iterations'] if mode == 'reverse' else '—'} | "
                    f"{m['warm_s']:.2f} | {m['compile_s']:.1f} | {mem.get('temp_size_in_bytes', 0) / 2**20:.1f} | "
                    f"{mem.get('total_bytes', 0) / 2**20:.1f} | "
                    f"{', '.join(f'{x:.4g}' for x in m['gradient'])} | {diff} |"
                )
        lines.append("")
    t = report["targets"]
    c = report["cold_gradient"]
    lines += [
        "Targets (issue):",
        "",
        f"- gradient ≥ 10× fewer realisation-orbits than the grid: {t['vs_grid']['ratio']:.1f}× against the cheapest "
        f"grid variant ({t['vs_grid']['grid']}) — {'met' if t['vs_grid']['met'] else 'NOT met'}"
        f" (all grid variants: {', '.join(f'{k} {r:.1f}×' for k, r in t['vs_grid']['all_ratios'].items())});",
        f"  In wall time (the gradient method's evaluations carry the tangents): gradient "
        f"{report['methods']['gradient']['wall_time_s']:.1f} s, "
        + ", ".join(f"{k} {v['wall_time_s']:.1f} s" for k, v in report["methods"].items() if k != "gradient")
        + ";",
        f"- gradient ≥ 3× fewer than CMA-ES: {t['vs_cma']['ratio']:.1f}× — {'met' if t['vs_cma']['met'] else 'NOT met'}"
        + (
            " (CMA-ES did not reach 1 % within its budget: the ratio is a lower bound)"
            if t["vs_cma"]["cma_capped"]
            else ""
        )
        + ";",
        f"- one whole worked-example optimisation (gradient, cold, including compilation) ≤ 2 min: "
        f"{c['wall_time_s']:.1f} s ({c['process_wall_time_s']:.1f} s with Python start and imports) — "
        f"{'met' if t['two_minutes']['met'] else 'NOT met'};",
        f"- peak memory < 2 GiB: {c['max_rss_bytes'] / 2**30:.2f} GiB peak RSS of that whole process "
        f"(ru_maxrss, the whole process) — {'met' if t['memory']['met'] else 'NOT met'}. "
        f"This benchmark's own process peaked at {meta['max_rss_gib_this_process']:.2f} GiB "
        f"(after the methods, before the forward/reverse comparison: {meta['max_rss_gib_after_methods']:.2f} GiB).",
        "",
        f"Load average (1 min) {meta['loadavg_start'][0]:.2f} at the start (before any work of this benchmark), "
        f"{meta['loadavg_end'][0]:.2f} at the end; during the run (every 10 s) "
        f"{meta['loadavg_1min_during']['min']:.2f} … {meta['loadavg_1min_during']['max']:.2f}, "
        f"mean {meta['loadavg_1min_during']['mean']:.2f} (this benchmark alone keeps the 2 cores busy, about 2). "
        + (
            "The machine is shared and other jobs were running during the run: timings are indicative."
            if meta["contention_during_run"]
            else "The machine is shared (a load of about 1 from other jobs, or from the tail of earlier ones, at the "
            "start), but the load did not exceed this benchmark's own during the run: little contention."
            if meta["loadavg_start"][0] > 0.5
            else "No contention seen."
        ),
        "",
    ]
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="n = 2000, chunk of 128 lanes")
    parser.add_argument("--n", type=int, default=None, help="realisations (default 10000, --quick 2000)")
    parser.add_argument("--cma-budget", type=int, default=400)
    parser.add_argument("--lanes", type=int, default=None, help="chunk of the forward/reverse comparison (512)")
    parser.add_argument("--skip-forward-reverse", action="store_true")
    parser.add_argument("--skip-coarse-to-fine", action="store_true")
    parser.add_argument("--cold-worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--report-only", action="store_true", help="rewrite design.md from design.json, run nothing")
    args = parser.parse_args()
    if args.report_only:
        report = json.loads((args.out / "design.json").read_text())
        meta = report["meta"]
        meta.pop("shared_machine", None)
        meta.setdefault("contention_during_run", bool(meta["loadavg_1min_during"]["max"] > 2.5))
        (args.out / "design.json").write_text(json.dumps(report, indent=2) + "\n")
        (args.out / "design.md").write_text(markdown(report))
        print(markdown(report))
        return
    n = args.n or (2000 if args.quick else 10000)
    if args.cold_worker:
        cold_worker(n)
        return
    lanes = args.lanes or (128 if args.quick else 512)
    load_start = os.getloadavg()
    print(f"design benchmark: n = {n}, load average {load_start}", flush=True)
    sampler = LoadSampler()
    p_target = target_probability(P_STAR, n, SETTINGS.safety_sigmas)

    # the cold run first, while this process is idle
    cold = cold_gradient(n)

    parts = build()
    warm = {"primal": warm_up(parts, n, False), "forward mode": warm_up(parts, n, True)}
    print(f"  warm-up {warm}", flush=True)
    cost = evaluation_cost(parts, n)
    print(f"  one evaluation (warm): {cost}", flush=True)
    reference = reference_optimum(parts, n, p_target)
    ref = np.array(reference["design"])
    print(
        f"  reference optimum {ref} (P_τ = {reference['p_tau']:.6f}, target {p_target:.6f}, "
        f"J_n bound active: {reference['lower_jn_active']})",
        flush=True,
    )

    methods = {"gradient": run_gradient(parts, n, p_target, ref)}
    methods["grid (bisection per J_n)"] = run_grid_bisection(parts, n, p_target, ref, prune=False)
    methods["grid (bisection, branch and bound)"] = run_grid_bisection(parts, n, p_target, ref, prune=True)
    if not args.skip_coarse_to_fine:
        methods["grid (coarse-to-fine 9×9)"] = run_grid_coarse_to_fine(parts, n, p_target, ref)
    methods["cma-es"] = run_cma(parts, n, p_target, ref, args.cma_budget)
    rss_after_methods = rss_gib()

    forward_reverse_rows = []
    if not args.skip_forward_reverse:
        for horizon in (HORIZON_S, HORIZON_S / 2):
            forward_reverse_rows.append(forward_reverse(lanes, horizon))

    import cma

    g = methods["gradient"]["realisation_orbits"]
    grids = {k: v for k, v in methods.items() if k.startswith("grid")}
    cheapest = min(grids, key=lambda k: grids[k]["realisation_orbits"])
    cma_row = methods["cma-es"]
    targets = dict(
        vs_grid=dict(
            grid=cheapest,
            ratio=grids[cheapest]["realisation_orbits"] / g,
            all_ratios={k: v["realisation_orbits"] / g for k, v in grids.items()},
            met=grids[cheapest]["realisation_orbits"] / g >= 10,
        ),
        vs_cma=dict(
            ratio=cma_row["realisation_orbits"] / g,
            met=cma_row["realisation_orbits"] / g >= 3,
            cma_capped=cma_row["first_evaluation_best_feasible_within_1pct"] is None,
        ),
        two_minutes=dict(wall_time_s=cold["wall_time_s"], met=cold["wall_time_s"] <= 120),
        memory=dict(max_rss_gib=cold["max_rss_bytes"] / 2**30, met=cold["max_rss_bytes"] < 2 * 2**30),
        gradient_converged=methods["gradient"]["status"] == "converged",
        gradient_reached_1pct=methods["gradient"]["reached_1pct"],
    )
    load_end = os.getloadavg()
    load_during = sampler.stop()
    problem = DesignProblem(*parts[:2], KEYS, SEED, n, HORIZON_S, parts[2])
    report = dict(
        meta=dict(
            date=datetime.now(UTC).strftime("%Y-%m-%d"),
            cpu=cpu_name(),
            cores=os.cpu_count(),
            machine=platform.machine(),
            jax=jax.__version__,
            cma=cma.__version__,
            aerostab=getattr(aerostab, "__version__", "?"),
            devices=", ".join(str(d) for d in jax.local_devices()),
            xla_flags=os.environ.get("XLA_FLAGS", ""),
            problem=(
                "samsat-qb50, circular 380 km, i = 51.6°, GOST 4401-81, no corotation, aero + gravity gradient, "
                "α0 = 0, Rayleigh tip-off σ = 0.05 °/s (orbital frame), horizon 5400 s, RK4 h = 10 s; "
                "Δx ∈ [0.005, 0.14] m, J_n ∈ [0.008, 0.03] kg m², minimise Δx, α* = 20°, p* = 0.95"
            ),
            n=n,
            seed=SEED,
            orbit_period_s=problem.orbit_period_s,
            chunk_size=problem.chunk_size,
            optimiser_settings=SETTINGS.__dict__ if hasattr(SETTINGS, "__dict__") else str(SETTINGS),
            tau_deg=TAU_DEG,
            feasibility_slack=SLACK,
            quick=args.quick,
            loadavg_start=list(load_start),
            loadavg_end=list(load_end),
            loadavg_1min_during=load_during,
            # this process keeps the 2 cores busy (a load of about 2): more than that is someone else's
            contention_during_run=bool(load_during["max"] > 2.5),
            max_rss_gib_after_methods=rss_after_methods,
            max_rss_gib_this_process=rss_gib(),
            max_rss_note="ru_maxrss of the whole process (peak resident set size)",
        ),
        p_target=p_target,
        reference=reference,
        warm_up_s=warm,
        evaluation_cost_s=cost,
        cold_gradient=cold,
        methods=methods,
        forward_reverse=forward_reverse_rows,
        targets=targets,
    )
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "design"
    (args.out / f"{stem}.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
    (args.out / f"{stem}.md").write_text(markdown(report))
    print(markdown(report))


if __name__ == "__main__":
    main()
