"""Teaching: the person in the loop (docs/design.md §8, the paper's "interactive learning mechanism").

:mod:`learch.teach.help` is the robot asking for help (a per-tick request with a reason);
:mod:`learch.teach.help_scores` scores it against actual trouble and chooses its thresholds on
validation data. :mod:`learch.teach.corrections` is how a correction joins a model (its
weight, the training until it holds, the roll-back when it breaks what the model did well),
shared by the page's trainer and the headless loop; :mod:`learch.teach.fix` whether a
correction's fix held (the trouble ahead at the take-over, gone when replayed from the start); :mod:`learch.teach.teacher` the scripted
stand-in for the person and the trouble it sees; :mod:`learch.teach.loop` the protocols
``demos``, ``corrections`` and ``asked`` with their held-out curves, fix and regression rates;
:mod:`learch.teach.run` a run over sessions (:mod:`learch.parallel`); :mod:`learch.teach.report`
their CSV, picture and tables. May import everything below :mod:`learch.repro` and
:mod:`learch.sweep`.
"""
