"""The learch-nav web app on viser (DESIGN §6): demonstrate, train, compare, correct.

``app.session`` holds every tab's state and the shared data
(no viser there), ``app.trainer`` trains in a background thread, ``app.gui`` wires viser
handles to sessions and ``app.server`` starts it all.
"""
