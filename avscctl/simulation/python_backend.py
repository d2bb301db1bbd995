"""The Python backend of `simulate`: the float walk, integrated by scipy.

Each derivative call evaluates the loop's `Plan` (every block once, in the
schedule's order); LSODA by default, or any `scipy.integrate.solve_ivp`
method. Loops with sampled blocks are sampled, held and integrated period
by period (`avscctl.simulation.sampled.integrate_sampled`). LSODA stops at
the knots of the input (where its slope changes) and nowhere else, so the
run does not depend on the time points between them.
"""

import numpy as np

from .backends import (FALLBACK_BUDGET, Solution, budget_refusal,
                       evaluation_marks)
from .compiled import METHODS as COMPILED_METHODS
from .drivers import integrate, limit_blas_threads
from .sampled import integrate_sampled, sampled_blocks

__all__ = ["PythonRunner"]

#: Methods of the compiled backend: asked for under ``"auto"`` they mean
#: "the default solver" once the Python path is taken.


class PythonRunner:
    """A loop on the Python path (see the module)."""

    name = "python"

    def __init__(self, sys, plan):
        self.sys, self.plan = sys, plan
        blocks, self.dt = sampled_blocks(plan)
        self.hybrid = bool(blocks)

    def solve(self, request):
        T = request.T
        if not self.plan.nstates:
            return Solution(T, np.zeros((0, T.size)))
        method = request.method
        if method is None or method in COMPILED_METHODS:
            method = "LSODA"
        # a budget of evaluations between two time points, always (asked
        # for or taken over from the compiled path): a run that stalls
        # fails in seconds; a max_step that alone asks for more is
        # refused before the first step
        budget = request.budget or FALLBACK_BUDGET
        marks = evaluation_marks(T, self.dt)
        refused = budget_refusal(request.max_step, marks, budget,
                                 "derivative evaluations", "the Python path")
        if refused is not None:
            return Solution(T[:1], request.X0[:, None], (T[0], refused, None))
        # the knots of the input: LSODA stops there, and only there
        stops = request.piecewise.stops
        solver = dict(method=method, rtol=request.rtol, atol=request.atol,
                      max_step=request.max_step, stops=stops, budget=budget,
                      marks=marks)
        with limit_blas_threads(request.blas_threads):
            if self.hybrid:
                t, X, failure, restarts = integrate_sampled(
                    self.plan, T, request.X0, request.ufun, request.envelope,
                    integrate, **solver)
            else:
                t, X, failure, restarts = integrate(
                    self.plan, T, request.X0, request.ufun,
                    request.envelope, **solver)
        return Solution(t, X, failure, True, tuple(restarts))

    def outputs(self, t, X, U):
        return self.plan.outputs(t, X, U)

    def jacobians(self, t, x, u):
        raise NotImplementedError("the Python path has no exact Jacobians")


def prepare(sys, plan, request):
    """The Python runner: it runs every loop."""
    return PythonRunner(sys, plan)

