"""A second click for actions that cannot be undone (Discard, Delete): a modal window with
the action's consequence, a button that does it, and Cancel (docs/design.md §6)."""

from __future__ import annotations

from typing import Callable

import viser

from learch_app.tabs.base import Page

CANCEL = "Cancel"


def confirm(page: Page, title: str, body: str, label: str, action: Callable[[], None],
            on_cancel: Callable[[], None] | None = None, color: str = "red",
            icon=viser.Icon.TRASH) -> None:
    """Ask before running ``action``: it runs (on the page's input thread) only if the
    ``label`` button of the modal is clicked; Cancel closes the modal, changes nothing and
    runs ``on_cancel`` (a redraw putting back a value the person had changed)."""
    gui = page.client.gui
    with gui.add_modal(title) as modal:
        gui.add_markdown(body)
        go = gui.add_button(label, color=color, icon=icon)
        cancel = gui.add_button(CANCEL)

    @go.on_click
    @page.ordered
    def _(_) -> None:
        modal.close()
        if on_cancel is not None:
            on_cancel()
        action()

    @cancel.on_click
    @page.ordered
    def _(_) -> None:
        modal.close()
        if on_cancel is not None:
            on_cancel()
