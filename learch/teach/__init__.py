"""Teaching: the person in the loop (DESIGN §8, the paper's "interactive learning mechanism").

:mod:`learch.teach.help` is the robot asking for help (a per-tick request with a reason);
:mod:`learch.teach.help_scores` scores it against actual trouble and chooses its thresholds on
validation data. May import everything below :mod:`learch.repro` and :mod:`learch.sweep`.
"""
