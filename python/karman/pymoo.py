"""A pymoo ``Problem`` of a karman study (docs/python.md, "pymoo").

The free variables are pymoo's variables (bounds from the study), the objectives are scaled by
their study scales and negated when maximised (pymoo minimises), and the constraints are pymoo's
inequality constraints ``G <= 0``, each scaled by its study scale: ``(bound - value) / scale``
for a lower bound, ``(value - bound) / scale`` for an upper one; equality constraints are
``H = (value - bound) / scale``. A population is evaluated in one :meth:`Problem.evaluate_many`
call (in parallel in Rust); a design karman cannot evaluate gets objectives and constraint
violations of :data:`FAILED` (dominated and infeasible).

Needs pymoo (``pip install pymoo``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pymoo.core.problem import Problem as _PymooProblem

from . import Problem

FAILED = 1e10
"""Objective and constraint value of a design karman cannot evaluate."""


class KarmanProblem(_PymooProblem):
    """The study ``problem`` (a :class:`karman.Problem` or a problem file path) for pymoo."""

    def __init__(self, problem: Problem | str, **kwargs: Any) -> None:
        if not isinstance(problem, Problem):
            problem = Problem.load(problem)
        self.karman = problem
        self.free = [i for i, v in enumerate(problem.variables) if not v.fixed]
        self._obj = problem.objectives
        self._ineq = [c for c in problem.constraints if c[2] != "equal"]
        self._eq = [c for c in problem.constraints if c[2] == "equal"]
        for name, k, *_ in [*self._obj, *problem.constraints]:
            if not 0 <= k < len(problem.output_names):
                raise ValueError(f"{name}: not among the study's outputs")
        lo = np.array([problem.variables[i].lower for i in self.free])
        hi = np.array([problem.variables[i].upper for i in self.free])
        super().__init__(
            n_var=len(self.free),
            n_obj=len(self._obj),
            n_ieq_constr=len(self._ineq),
            n_eq_constr=len(self._eq),
            xl=lo,
            xu=hi,
            **kwargs,
        )

    def full(self, X: np.ndarray) -> np.ndarray:
        """Every variable's values from rows of free variables' values."""
        X = np.atleast_2d(X)
        base = np.array([v.lower for v in self.karman.variables])
        full = np.tile(base, (len(X), 1))
        full[:, self.free] = X
        return full

    def objectives_of(self, values: np.ndarray) -> np.ndarray:
        """pymoo's F (scaled, minimisation form) of output rows ``values``."""
        F = np.empty((len(values), len(self._obj)))
        for j, (_, k, sense, scale) in enumerate(self._obj):
            sign = -1.0 if sense == "maximise" else 1.0
            F[:, j] = sign * values[:, k] / scale
        return F

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        r = self.karman.evaluate_many(self.full(X))
        v = r.values
        failed = np.isnan(v).any(axis=1)
        F = self.objectives_of(v)
        G = np.empty((len(v), len(self._ineq)))
        for j, (_, k, kind, bound, scale) in enumerate(self._ineq):
            G[:, j] = (bound - v[:, k]) / scale if kind == "lower" else (v[:, k] - bound) / scale
        F[failed] = FAILED
        G[failed] = FAILED
        out["F"] = F
        if self._ineq:
            out["G"] = G
        if self._eq:
            H = np.empty((len(v), len(self._eq)))
            for j, (_, k, _, bound, scale) in enumerate(self._eq):
                H[:, j] = (v[:, k] - bound) / scale
            H[failed] = FAILED
            out["H"] = H
