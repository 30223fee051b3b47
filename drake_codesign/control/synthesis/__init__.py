"""The synthesis wing: what makes a certificate (solvers live here, nowhere else in control/).

* :mod:`.settings`: :class:`~.settings.SynthesisSettings`, the presets, config loading.
* :mod:`.engine`: Drake's native SOS (indeterminates, SOS constraints, the solver chosen
  once with a fallback, step reports).
* :mod:`.axes`: the per-axis structure (one SOS program per block) of the 8-state modes;
  :mod:`.rate_axes` the same for flat-rate; :mod:`.trig_bounds` and
  :mod:`.uncertain_model` the proven bounds the programs use.
* :mod:`.paper_program`: the paper's eq. (sosopt), with :mod:`.ellipsoid` (the hover-model
  LMI alternation) as its convex start.
* :mod:`.assemble` (with :mod:`.paper_certificate`, :mod:`.rate_certificate`): from a
  synthesis result to a :class:`~drake_codesign.control.certificate.Certificate`;
  :func:`.assemble.synthesize_certificate` is the one entry point.
* :mod:`.lqr_baseline`: Drake's LQR, the comparison the benchmarks print.
"""
