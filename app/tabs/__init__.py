"""The four tabs of the page, one module each (docs/design.md §6): :mod:`~learch_app.tabs.demonstrate` (with
:mod:`~learch_app.tabs.saved`, the saved demonstrations), :mod:`~learch_app.tabs.train`,
:mod:`~learch_app.tabs.compare`, :mod:`~learch_app.tabs.correct`. Each builds its viser handles, wires each
handle to one session method, and redraws from the episode's frozen view;
:mod:`~learch_app.tabs.base` holds what they share (:class:`~learch_app.tabs.base.Page`).
"""
