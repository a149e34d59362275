"""The reproduction of the paper's experiments, its figures, and the benchmark.

Top of the library: may import every other folder of :mod:`learch` (never the CLI or the app).

* :mod:`~learch.repro.experiments`: :func:`~learch.repro.experiments.run_all`, the face;
* :mod:`~learch.repro.settings` (sizes, seeds, fixed choices), :mod:`~learch.repro.records`
  (the plain results), :mod:`~learch.repro.training` (demonstrations, fits, start splits);
* the experiments: :mod:`~learch.repro.simple_worlds` (Figs. 1-3),
  :mod:`~learch.repro.gateways` (Figs. 4-5), :mod:`~learch.repro.complex_world` (Figs. 7,
  10), :mod:`~learch.repro.behaviour` (Figs. 8, 11);
* the verdicts: :mod:`~learch.repro.verdicts` (the :class:`~learch.repro.verdicts.Claim`
  record), :mod:`~learch.repro.claims` and :mod:`~learch.repro.behaviour_claims` (one
  function per paper claim);
* the files: :mod:`~learch.repro.outputs` (CSVs, PNGs), :mod:`~learch.repro.figures`
  (matplotlib), :mod:`~learch.repro.report` (``RESULTS.md``);
* :mod:`~learch.repro.bench`: the benchmark behind ``learch-nav bench``.
"""
