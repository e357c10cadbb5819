"""Paper B's constrained GA on pymoo's mixed-variable genetic algorithm (no home-made GA).

Variables as paper B poses them: r_i and r_c real (m), n integer (turns), I real (A). Single-objective
mode maximizes the yield torque (pymoo minimizes -T); multi-objective mode trades torque against mass
and the coil time constant L/R (which bounds the current bandwidth) with rank-and-crowding survival.

Each generation's population is evaluated as a batch: the rows are split into chunks and mapped over
an executor (`mract.design.distributed`), so the same seeded run gives the same numbers in-process,
on a LocalCluster or on a remote Dask cluster.

Like paper B ("rounded to meet the practical requirements of mechanical processing"), the GA's
optimum is finally rounded: radii to 0.1 mm (r_i up, so the coil still fits) and the current down to
10 mA (so I <= I_max still holds); the rounded design is re-evaluated and used if it is feasible.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from pymoo.core.callback import Callback
from pymoo.core.mixed import MixedVariableDuplicateElimination, MixedVariableGA, MixedVariableMating
from pymoo.core.problem import Problem
from pymoo.core.repair import Repair
from pymoo.core.variable import Integer, Real
from pymoo.optimize import minimize
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

from mract.design import geometry as geo
from mract.design import problem as prob
from mract.design.distributed import Executor, InProcess, chunks
from mract.design.spec import DesignSpec

VARIABLES = ("r_i", "r_c", "n", "I")


def _fitness_chunk(spec: DesignSpec, rows: np.ndarray):
    """What a worker runs: objectives and constraints for a block of designs."""
    return prob.batch_fitness(spec, rows)


class ClutchProblem(Problem):
    def __init__(self, spec: DesignSpec, executor: Executor):
        v = spec.variables
        variables = {
            "r_i": Real(bounds=(v.r_i_min_m, v.r_i_max_m)),
            "r_c": Real(bounds=(v.r_c_min_m, v.r_c_max_m)),
            "n": Integer(bounds=(v.turns_min, v.turns_max)),
            "I": Real(bounds=(v.current_min_A, v.current_max_A)),
        }
        n_obj = 1 if spec.optimizer.mode == "single" else len(prob.OBJECTIVES)
        super().__init__(vars=variables, n_obj=n_obj, n_ieq_constr=len(prob.CONSTRAINT_NAMES))
        self.spec = spec
        self.executor = executor
        self.evaluations = 0

    def _evaluate(self, X, out, *args, **kwargs):
        rows = np.array([[x["r_i"], x["r_c"], x["n"], x["I"]] for x in X], dtype=float)
        parts = chunks(rows, 2 * self.executor.workers) if self.executor.workers > 1 else [rows]
        results = self.executor.map(functools.partial(_fitness_chunk, self.spec), parts)
        out["F"] = np.vstack([r[0] for r in results])
        out["G"] = np.vstack([r[1] for r in results])
        self.evaluations += len(rows)


class GeometricEquality(Repair):
    """Enforce paper B's equality r_c + l_a = r_i by setting r_i from r_c and n (clipped to its bounds).

    Eliminating an equality this way is the usual GA treatment: a random r_i would almost never hit it.
    A design whose coil cannot fit even at the largest r_i keeps r_i at that bound and stays
    infeasible through the "r_c + l_a = r_i" constraint.
    """

    def _do(self, problem, X, **kwargs):
        lo, hi = problem.vars["r_i"].bounds
        for x in X:
            g = geo.build(problem.spec.geometry, float(x["r_i"]), float(x["r_c"]), int(x["n"]))
            x["r_i"] = float(min(max(g.r_c + g.l_a, lo), hi))
        return X


class _History(Callback):
    """Per generation: evaluations so far, best feasible torque, share of feasible designs."""

    def __init__(self, on_generation=None):
        super().__init__()
        self.rows: list[tuple[int, float, float]] = []
        self.on_generation = on_generation

    def notify(self, algorithm):
        pop = algorithm.pop
        feasible = pop.get("CV")[:, 0] <= 0.0
        torque = -pop.get("F")[:, 0]
        best = float(torque[feasible].max()) if feasible.any() else float("nan")
        self.rows.append((int(algorithm.evaluator.n_eval), best, float(feasible.mean())))
        if self.on_generation is not None:
            self.on_generation(algorithm.n_gen)


@dataclass(frozen=True)
class OptimizationResult:
    spec: DesignSpec
    best: prob.Evaluation  # the rounded optimum (or the raw one if rounding broke a constraint)
    raw: prob.Evaluation  # the GA's optimum as found
    rounded: bool
    history: list  # (evaluations, best feasible torque N m, feasible share) per generation
    pareto: list = field(default_factory=list)  # Evaluations of the final non-dominated set (multi mode)
    evaluations: int = 0
    executor: str = "in-process"


def round_design(spec: DesignSpec, ev: prob.Evaluation) -> tuple[prob.Evaluation, bool]:
    """Round like a machinist: r_c to 0.1 mm, r_i up to 0.1 mm, I down to 10 mA; keep it if feasible."""
    r_c = round(ev.r_c_m * 1e4) / 1e4
    r_i = math.ceil(ev.r_i_m * 1e4 - 1e-9) / 1e4
    current = math.floor(ev.current_A * 100 + 1e-9) / 100
    cand = prob.evaluate(spec, r_i, r_c, ev.turns, current)
    if cand.feasible:
        return cand, True
    # r_c rounded up may push the coil past r_i: try the other direction before giving up
    cand = prob.evaluate(spec, r_i, math.floor(ev.r_c_m * 1e4) / 1e4, ev.turns, current)
    return (cand, True) if cand.feasible else (ev, False)


def optimize(spec: DesignSpec, executor: Executor | None = None, on_generation=None) -> OptimizationResult:
    """Run paper B's GA for `spec` (seeded by spec.optimizer.seed) and return the optimum and history."""
    executor = executor or InProcess()
    o = spec.optimizer
    problem = ClutchProblem(spec, executor)
    kwargs = {} if o.mode == "single" else {"survival": RankAndCrowding()}
    repair = GeometricEquality()
    # the repair must go to the mating too: pymoo's GA hands its `repair` only to the initial sampling
    mating = MixedVariableMating(eliminate_duplicates=MixedVariableDuplicateElimination(), repair=repair)
    algorithm = MixedVariableGA(pop_size=o.population, repair=repair, mating=mating, **kwargs)
    history = _History(on_generation)
    res = minimize(problem, algorithm, ("n_gen", o.generations), seed=o.seed, callback=history, verbose=False)
    pop = res.algorithm.pop
    feasible = pop.get("CV")[:, 0] <= 0.0
    if not feasible.any():
        raise RuntimeError("the GA found no feasible design; widen the spec's bounds or limits")
    torque = -pop.get("F")[:, 0]
    idx = int(np.flatnonzero(feasible)[np.argmax(torque[feasible])])
    x = pop[idx].X
    raw = prob.evaluate(spec, float(x["r_i"]), float(x["r_c"]), int(x["n"]), float(x["I"]))
    best, rounded = round_design(spec, raw)
    pareto = []
    if o.mode == "multi":
        for ind in res.opt:
            if ind.CV[0] <= 0.0:
                xx = ind.X
                pareto.append(prob.evaluate(spec, float(xx["r_i"]), float(xx["r_c"]), int(xx["n"]), float(xx["I"])))
        pareto.sort(key=lambda e: e.torque_Nm)
    return OptimizationResult(spec, best, raw, rounded, history.rows, pareto, problem.evaluations, executor.name)
