"""The learch-nav web app on viser (docs/design.md §6): demonstrate, train, compare, correct.

No viser below the GUI layer:

* ``app.store`` (:class:`~app.store.AppState`): what every browser tab shares, the saved
  demonstrations and, through ``app.trainer`` (with ``app.slots``), the models trained in a
  background thread;
* ``app.episodes``: one state machine per activity (demonstrate, compare, correct), each with
  its lock and a frozen ``view()``; ``app.session`` holds one tab's three episodes;
* ``app.text``: the words on the page; ``app.policies``, ``app.errors``: shared vocabulary.

With viser: ``app.tabs`` (one module per tab, handles wired to session methods),
``app.gui`` (one browser tab's page), ``app.server`` (starts it all), ``app.screenshots``.
"""
