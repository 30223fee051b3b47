"""The synthesis wing: what makes a certificate (solvers live here, nowhere else in control/).

* :mod:`.settings`: :class:`~.settings.SynthesisSettings`, the presets, config loading.
* :mod:`.engine`: Drake's native SOS (indeterminates, SOS constraints, the solver chosen
  once with a fallback, step reports); the shared 1-D searches are solver-free
  (:mod:`~drake_codesign.control.multiplier_search`).
* One synthesis per model (:data:`.assemble.SYNTHESES`): :mod:`.paper_program` (model
  ``taylor``, the paper's eq. (sosopt), with :mod:`.trig_bounds` its proven remainders);
  :mod:`.axes` (model ``axes``, one SOS program per block of the 8-state modes;
  :mod:`.rate_axes` the same for flat-rate); :mod:`.sampled_rate` (model ``sampled``);
  :mod:`.ellipsoid` (model ``hover``, one ellipsoid on :mod:`.uncertain_model`'s hover
  model, re-checked by :mod:`.vertex_check`; also the paper program's convex start).
* :mod:`.assemble` (with :mod:`.paper_certificate`, :mod:`.rate_certificate`): from a
  synthesis result to a :class:`~drake_codesign.control.certificate.Certificate`;
  :func:`.assemble.synthesize_certificate` is the one entry point.
* :mod:`.lqr_baseline`: Drake's LQR, the comparison the benchmarks print.
"""
