"""Research models screened for issue 12 that no certificate uses (not part of the package).

* :mod:`.wind_rate`: the sampled flat-rate blocks under a bounded-RATE wind, the set
  centred on the closed loop's equilibrium under the current wind.
* :mod:`.integral_rate`: the same with a discrete integral of each axis' position error.

Both are sound proof structures whose programs the screening scripts beside them
(``analysis/wind_rate_flat_rate.py``, ``analysis/integral_flat_rate.py``,
``analysis/wind_levers_flat_rate.py``) found infeasible at wind 0.5 (docs/DESIGN.md). They
live here, not in ``drake_codesign.control.synthesis``, which holds only what ships.
Import them as ``research_models.<name>`` with ``analysis/`` on the path (a script's own
directory; the tests get it from ``pythonpath`` in pyproject.toml).
"""
