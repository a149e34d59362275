"""The learch-nav web app on viser (docs/design.md §6): demonstrate, train, compare, correct.

No viser below the GUI layer (the import contracts of pyproject.toml, tests/test_app_layers.py):

* ``learch_app.store`` (:class:`~learch_app.store.AppState`): what every browser tab shares, the saved
  demonstrations and, through ``learch_app.trainer`` (with ``learch_app.slots``), the models trained in a
  background thread, published as snapshots every tab may act with at once (``learch_app.sharing``);
* ``learch_app.episodes``: one state machine per activity (demonstrate, compare, correct), each with
  its lock and a frozen ``view()``; ``learch_app.session`` holds one tab's episodes and is its way
  to the trainer;
* ``learch_app.text``: the words on the page; ``learch_app.policies``, ``learch_app.errors``: shared vocabulary.

With viser: ``learch_app.tabs`` (one module per activity, listed in ``learch_app.tabs.ACTIVITIES``,
handles wired to session methods), ``learch_app.gui`` (one browser tab's page),
``learch_app.server`` (starts it all), ``learch_app.screenshots``.
"""
