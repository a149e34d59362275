"""The learch-nav web app on viser (docs/design.md §6): demonstrate, train, compare, correct.

No viser below the GUI layer:

* ``learch_app.store`` (:class:`~learch_app.store.AppState`): what every browser tab shares, the saved
  demonstrations and, through ``learch_app.trainer`` (with ``learch_app.slots``), the models trained in a
  background thread;
* ``learch_app.episodes``: one state machine per activity (demonstrate, compare, correct), each with
  its lock and a frozen ``view()``; ``learch_app.session`` holds one tab's three episodes;
* ``learch_app.text``: the words on the page; ``learch_app.policies``, ``learch_app.errors``: shared vocabulary.

With viser: ``learch_app.tabs`` (one module per tab, handles wired to session methods),
``learch_app.gui`` (one browser tab's page), ``learch_app.server`` (starts it all), ``learch_app.screenshots``.
"""
