"""Teaching: the person in the loop (DESIGN §8).

:mod:`learch.teach.corrections` is how a correction joins a model (its weight, the training
until it holds, the roll-back when it breaks what the model did well), shared by the page's
trainer and the headless loop; :mod:`learch.teach.teacher` the scripted stand-in for the
person and the trouble it sees; :mod:`learch.teach.loop` the protocols ``demos``,
``corrections`` and ``asked`` with their held-out curves, fix and regression rates;
:mod:`learch.teach.report` their CSV, picture and table. Sits above :mod:`learch.parallel`
and :mod:`learch.evaluation`, below :mod:`learch.repro`, :mod:`learch.sweep` and the commands.
"""
