"""The planner's MathematicalProgram, built once per problem and reused by every solve.

Every stage of every start solves the same program but for its objective (the
smooth robustness at that stage's C) and, in the last stage, a lower bound on it
(the margin constraint). :class:`WaypointProgram` builds the decision variables,
the kinematic rows and the workspace box once; its one cost calls whichever
:class:`~drake_codesign.planning.problem.RobustnessFunction` :meth:`WaypointProgram.solve`
was given, so a stage costs ``Solve`` only. Drake's ``PyFunctionConstraint``
has no bound setter in pydrake, so the program with the margin constraint is a
second one, built on first use, whose constraint reads the current bound.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.solvers import (
    IpoptSolver,
    MathematicalProgram,
    MathematicalProgramResult,
    SnoptSolver,
    SolverOptions,
)

from drake_codesign.planning.constraints import add_waypoint_constraints
from drake_codesign.planning.problem import PlanningProblem, RobustnessFunction


class WaypointProgram:
    """The free waypoints, their linear constraints, a swappable objective, an optional margin.

    Args:
        problem: the planning problem (its shapes, rows, starts and workspace).
        tightening: relative shrink of the kinematic bounds (see
            :func:`~drake_codesign.planning.constraints.add_waypoint_constraints`).

    Attributes:
        builds: how many MathematicalPrograms were built so far (1 or 2).
    """

    def __init__(self, problem: PlanningProblem, tightening: float):
        self._problem = problem
        self._tightening = tightening
        self._function: RobustnessFunction | None = None
        self._required = -math.inf
        self._programs: dict[bool, tuple[MathematicalProgram, np.ndarray]] = {}
        self.builds = 0

    def _program(self, constrained: bool) -> tuple[MathematicalProgram, np.ndarray]:
        """The program with (``constrained``) or without the margin constraint, built once."""
        if constrained not in self._programs:
            problem = self._problem
            prog = MathematicalProgram()
            variables = prog.NewContinuousVariables(int(np.prod(problem.variable_shape)), "p")
            add_waypoint_constraints(
                prog,
                variables.reshape(problem.variable_shape),
                problem.rows,
                problem.start_positions,
                problem.start_velocities,
                problem.workspace_lower,
                problem.workspace_upper,
                tightening=self._tightening,
            )
            prog.AddCost(self._cost, variables, description="minus smooth robustness")
            if constrained:
                # lower bound 0 on smooth - required: the bound lives in the function
                prog.AddConstraint(self._margin, [0.0], [np.inf], variables, description="margin")
            self._programs[constrained] = (prog, variables)
            self.builds += 1
        return self._programs[constrained]

    def _cost(self, x: np.ndarray) -> float | AutoDiffXd:
        return self._function.cost(x)

    def _margin(self, x: np.ndarray) -> np.ndarray:
        """smooth(x) - required, as a length-1 array (>= 0 is the margin constraint)."""
        return self._function.constraint(x) - self._required

    def solve(
        self,
        solver: SnoptSolver | IpoptSolver,
        solver_options: SolverOptions,
        function: RobustnessFunction,
        x0: np.ndarray,
        required_smooth: float | None,
    ) -> tuple[MathematicalProgramResult, np.ndarray]:
        """Maximizes ``function`` from ``x0`` (flat, m), with smooth >= ``required_smooth``.

        Returns:
            the solver's result and the solution (flat free waypoints, m).
        """
        constrained = required_smooth is not None
        prog, variables = self._program(constrained)
        self._function = function
        self._required = float(required_smooth) if constrained else -math.inf
        result = solver.Solve(prog, x0, solver_options)
        return result, result.GetSolution(variables)
