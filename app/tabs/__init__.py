"""The four tabs of the page, one module each (docs/design.md §6): :mod:`~app.tabs.demonstrate` (with
:mod:`~app.tabs.saved`, the saved demonstrations), :mod:`~app.tabs.train`,
:mod:`~app.tabs.compare`, :mod:`~app.tabs.correct`. Each builds its viser handles, wires each
handle to one session method, and redraws from the episode's frozen view;
:mod:`~app.tabs.base` holds what they share (:class:`~app.tabs.base.Page`).
"""
