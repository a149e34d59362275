"""The episodes a browser tab has in progress, one state machine per activity (docs/design.md §6).

* :mod:`learch_app.episodes.demonstrate`: a person drives; saved as a ``human`` demonstration.
* :mod:`learch_app.episodes.compare`: two policies replayed side by side.
* :mod:`learch_app.episodes.correct`: a model drives, the person takes over, a ``correction`` is saved.
* :mod:`learch_app.episodes.common`: what they share (starts, command checks, pacing, live figures).

Each episode has its own lock and no viser. Its ``view()`` is a frozen snapshot taken under
that lock: the page draws from views only, never from the live episode.
"""
