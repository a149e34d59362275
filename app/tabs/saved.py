"""The Saved demonstrations folder of the Demonstrate tab: counts, the episodes as a table
(:mod:`learch_app.episodes_table`: figures, sort, outliers), a label per file, Trim, download,
delete (to the trash folder, with Undo), upload (a file already saved is refused, "already
saved as ...").

viser's page says "File uploaded successfully" once the bytes have arrived, whatever the app
makes of them; the app removes that notice (:func:`learch_app.viser_shims.hide_upload_notice`) and
shows its own: ``Uploaded``, or ``Upload refused`` with the reason (any failure, expected or
not; unexpected ones also go to the server's log).
"""

from __future__ import annotations

import viser

from learch_app import text
from learch_app.episodes_table import COLUMNS, sort_rows, table_html
from learch_app.tabs.base import Page
from learch_app.tabs.confirm import confirm
from learch_app.viser_shims import hide_upload_notice

NONE = "(none)"
NO_LABEL = "(no label)"
LABELS = (NO_LABEL, "good", "bad", "review")
SORT_TITLES = {c.title: c.field for c in COLUMNS}


class SavedPanel:
    """Saved demonstrations: counts per scenario and source, the table of every file's
    figures (sorted as chosen), one file picked to label, trim, download or delete, and an
    upload button (validated by the demonstration loader)."""

    def __init__(self, page: Page):
        self.page = page
        gui = page.client.gui
        with gui.add_folder("Saved demonstrations"):
            self.gui_counts = gui.add_markdown("")
            self.gui_sort = gui.add_dropdown("Sort by", tuple(SORT_TITLES), initial_value="file")
            self.gui_descending = gui.add_checkbox("Descending", False)
            self.gui_table = gui.add_html("")
            self.gui_pick = gui.add_dropdown("Saved file", [NONE])
            self.gui_label = gui.add_dropdown("Label", LABELS)
            self.gui_trim_from = gui.add_number("Trim from tick", 0, min=0, step=1)
            self.gui_trim_to = gui.add_number("Trim to tick", 0, min=0, step=1)
            self.gui_trim = gui.add_button("Trim", icon=viser.Icon.SCISSORS)
            self.gui_download = gui.add_button("Download", icon=viser.Icon.DOWNLOAD)
            self.gui_delete = gui.add_button("Delete", color="red", icon=viser.Icon.TRASH)
            self.gui_undo_delete = gui.add_button("Undo delete", icon=viser.Icon.ARROW_BACK_UP,
                                                  visible=False)
            self.gui_upload = gui.add_upload_button(
                "Upload demonstration", icon=viser.Icon.UPLOAD, mime_type="*/*")
        self.version = -1
        """The data version last drawn."""
        self._shown: tuple = ()
        """The file (name, record) whose label and ticks the Label and Trim fields show."""
        self.deleted: list[tuple[str, object]] = []
        """``(name, path in the trash)`` of this tab's deletes, last one last (Undo)."""
        self._wire()

    def _wire(self) -> None:
        page, state = self.page, self.page.state

        for handle in (self.gui_sort, self.gui_descending):
            @handle.on_update
            @page.ordered
            def _(_) -> None:
                self.draw_table()

        @self.gui_pick.on_update
        @page.ordered
        def _(event) -> None:
            if event.client is not None:
                self._show_pick()

        @self.gui_label.on_update
        @page.ordered
        def _(event) -> None:
            name = self.gui_pick.value
            if event.client is None or name == NONE:
                return
            label = None if self.gui_label.value == NO_LABEL else self.gui_label.value
            if page.attempt(state.set_label, name, label) is not None:
                page.notify("Label saved", text.label_notice(name, label))
            self.draw()

        @self.gui_trim.on_click
        @page.ordered
        def _(_) -> None:
            self._trim(self.gui_pick.value, int(self.gui_trim_from.value),
                       int(self.gui_trim_to.value))

        @self.gui_download.on_click
        @page.ordered
        def _(_) -> None:
            name = self.gui_pick.value
            data = page.attempt(state.read, name)
            if data is not None:
                page.download(name, data)

        @self.gui_delete.on_click
        @page.ordered
        def _(_) -> None:
            name = self.gui_pick.value
            if name == NONE:
                return
            confirm(page, f"Delete {name}?", text.DELETE_BODY, "Move to trash",
                    lambda: self._delete(name))

        @self.gui_undo_delete.on_click
        @page.ordered
        def _(_) -> None:
            if not self.deleted:
                return
            name, trashed = self.deleted.pop()
            entry = page.attempt(state.restore, trashed, name, title="Undo refused")
            if entry is not None:
                page.notify("Restored", text.uploaded_notice(name, entry))
                self.gui_pick.options = [e.name for e in state.entries()]
                self.gui_pick.value = name
            self.draw()

        @self.gui_upload.on_upload
        @page.ordered
        def _(_) -> None:
            upload = self.gui_upload.value
            entry = page.attempt(state.upload, upload.name, upload.content,
                                 title="Upload refused")
            hide_upload_notice(page.client, self.gui_upload)
            if entry is not None:
                page.notify("Uploaded", text.uploaded_notice(upload.name, entry))
            self.draw()

    def _trim(self, name: str, first: int, last: int) -> None:
        """Trim: the new file is saved; the original goes to the trash only once confirmed."""
        if name == NONE:
            return
        entry = self.page.attempt(self.page.state.trim, name, first, last, title="Trim refused")
        self.draw()
        if entry is None:
            return
        self.page.notify("Trimmed", text.trimmed_notice(name, entry, first, last))
        confirm(self.page, "Keep the original too?", text.trim_original_body(name, entry),
                "Move the original to trash", lambda: self._delete(name), on_cancel=None)

    def _show_pick(self) -> None:
        """The picked file's label and ticks in the Label and Trim fields."""
        entry = next((e for e in self.page.state.entries() if e.name == self.gui_pick.value),
                     None)
        self._shown = (self.gui_pick.value, None if entry is None else id(entry.demo))
        with self.page.drawing():
            self.gui_label.value = NO_LABEL if entry is None or entry.demo.label is None \
                else entry.demo.label
            length = 0 if entry is None else len(entry.demo.commands)
            self.gui_trim_from.value = 0 if entry is None else entry.demo.instances_from
            self.gui_trim_to.max = max(length, 1)
            self.gui_trim_from.max = max(length - 1, 0)
            self.gui_trim_to.value = length

    def draw_table(self) -> None:
        key = SORT_TITLES.get(self.gui_sort.value, "name")
        rows = sort_rows(self.page.state.episode_rows(), key, self.gui_descending.value)
        with self.page.drawing():
            self.gui_table.content = table_html(rows, key, self.gui_descending.value)

    def _delete(self, name: str) -> None:
        trashed = self.page.attempt(self.page.state.delete, name)
        if name not in {e.name for e in self.page.state.entries()}:
            if trashed is not None:
                self.deleted.append((name, trashed))
            self.page.notify("Deleted", text.deleted_notice(name, trashed))
        self.draw()

    def draw(self) -> None:
        state = self.page.state
        with self.page.drawing():
            self.gui_undo_delete.visible = bool(self.deleted)
            self.version = state.version
            self.gui_counts.content = text.saved_counts(state.counts(), state.warnings)
            names = [e.name for e in state.entries()] or [NONE]
            current = self.gui_pick.value
            self.gui_pick.options = names
            self.gui_pick.value = current if current in names else names[-1]
        entry = next((e for e in state.entries() if e.name == self.gui_pick.value), None)
        if self._shown != (self.gui_pick.value, None if entry is None else id(entry.demo)):
            self._show_pick()  # another file, or its label changed: not on every redraw
        self.draw_table()
