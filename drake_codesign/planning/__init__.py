"""Fly-by-Logic planning: min-jerk splines, linear kinematic constraints, the planner.

- :mod:`.minjerk` -- the spline primitive and its linear sample maps;
- :mod:`.shapes` -- the segment families: min-jerk (default) and min-snap;
- :mod:`.constraints` -- continuous-time |v|, |a|, |j|, |snap| limits as linear rows;
- :mod:`.problem` -- a mission's planning data and the objective with its gradient;
- :mod:`.initial_guess` -- feasible starting points (region tours, noise, hover);
- :mod:`.planner` -- the MathematicalProgram, solver choice, multi-start, continuation;
- :mod:`.continuous` -- the certified continuous-time robustness bound;
- :mod:`.result` -- :class:`PlanResult`.
"""

from drake_codesign.planning.planner import PlannerOptions, plan
from drake_codesign.planning.result import PlanResult, StartOutcome

__all__ = ["PlanResult", "PlannerOptions", "StartOutcome", "plan"]
