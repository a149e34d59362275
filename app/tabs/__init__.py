"""The activities of the page, one module each (docs/design.md §6): :mod:`~learch_app.tabs.demonstrate`
(with :mod:`~learch_app.tabs.saved`, the saved demonstrations), :mod:`~learch_app.tabs.train`,
:mod:`~learch_app.tabs.compare`, :mod:`~learch_app.tabs.correct`. Each is a
:class:`~learch_app.tabs.base.ActivityTab`: it builds its viser handles, wires each handle to one
session method, redraws from the episode's frozen view, and gives the picture the scene shows;
:mod:`~learch_app.tabs.base` holds what they share (:class:`~learch_app.tabs.base.Page`).

:data:`ACTIVITIES` is the page's list: a new activity is one module and one line here.
"""

from learch_app.tabs.compare import CompareTab
from learch_app.tabs.correct import CorrectTab
from learch_app.tabs.demonstrate import DemonstrateTab
from learch_app.tabs.train import TrainTab

ACTIVITIES = (DemonstrateTab, TrainTab, CompareTab, CorrectTab)
"""The activities, in the order of their buttons; the first one's picture stands in for an
activity that has none yet (Train before its first model)."""
