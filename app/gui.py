"""The page of one browser tab: viser handles wired to a :class:`~app.session.Session`.

Four tabs, ``Demonstrate``, ``Train``, ``Compare``, ``Correct`` (DESIGN §6). Every callback is
tiny: it calls one Session method (through :meth:`ClientView.attempt`, which turns a refused
action into a notification) and then one redraw function that updates the handles inside
``client.atomic()``. All state lives in the Session and the shared AppState; the replay
ticker of :mod:`app.server` calls :meth:`ClientView.tick` to pace Play and refresh plots.

Keyboard (viser's camera already uses the arrow keys and W/A/S/D/Q/E): ``I`` up, ``J`` left,
``K`` down, ``L`` right, ``Space`` stop, ``U`` undo. The keys drive Correct while it is taken
over, Demonstrate otherwise.
"""

from __future__ import annotations

import queue
import threading
import traceback
from typing import Callable

import numpy as np
import viser
import viser.uplot

from learch.render import image as render
from app.session import (
    AppError,
    CompareEpisode,
    CorrectEpisode,
    CorrectPhase,
    DemoPhase,
    Play,
    PolicyKey,
    PolicyKind,
    Session,
    StartMode,
    UploadError,
    markdown_table,
)
from app.trainer import SlotStatus
from learch.core.errors import UserError
from learch.core.world import COMMANDS

TABS = ("Demonstrate", "Train", "Compare", "Correct")
HOTKEYS = {"up": "I", "left": "J", "stop": "space", "right": "L", "down": "K"}
KEYS_HELP = ("Keys: **I** up, **J** left, **K** down, **L** right, **Space** stop, **U** undo "
             "(they drive Correct while you have taken over, Demonstrate otherwise).")
PANEL_WIDTH = 940
"""Pixels; at 1280 wide, viser's notifications (about 300 px, right of the panel) still fit."""
CURVES = (
    ("classifier training error", "#1f77b4"),
    ("error with loss", "#d62728"),
    ("error without loss", "#2ca02c"),
)


def _label(command: str) -> str:
    return command.capitalize()


class ClientView:
    """The handles of one browser tab and the session they drive."""

    def __init__(self, client: viser.ClientHandle, session: Session):
        self.client = client
        self.session = session
        self.state = session.state
        self._draw_lock = threading.Lock()
        self._train_version = -1
        self._data_version = -1
        self._announced = False
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._worker = threading.Thread(target=self._work, daemon=True,
                                        name=f"learch-input-{client.client_id}")
        self._worker.start()
        gui = client.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        gui.main_panel.dock_left()
        gui.main_panel.set_width(PANEL_WIDTH)
        names = self.state.scenario_names()
        policy_labels = [key.label for key in self.state.policy_keys()]
        gui.add_markdown("**learch-nav**: multi-step LEARCH (Yu & Wang 2014): demonstrate, "
                         "train, compare N=1 with N=5, correct.")
        self.gui_tabs = gui.add_tab_group()

        # ------------------------------------------------------------------ Demonstrate
        demo = self.session.demonstrate
        with self.gui_tabs.add_tab("Demonstrate", viser.Icon.HAND_FINGER):
            self.gui_demo_image = gui.add_image(self._demo_image(), format="png")
            self.gui_demo_status = gui.add_markdown("")
            self.gui_demo_commands = gui.add_button_group("Command",
                                                          [_label(c) for c in COMMANDS])
            self.gui_demo_undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP)
            self.gui_demo_finish = gui.add_button("Finish", color="green",
                                                  icon=viser.Icon.DEVICE_FLOPPY)
            self.gui_demo_discard = gui.add_button("Discard", color="red", icon=viser.Icon.TRASH)
            self.gui_demo_scenario = gui.add_dropdown("Scenario", names,
                                                      initial_value=demo.scenario.name)
            self.gui_demo_start = gui.add_dropdown("Start", [m.value for m in StartMode],
                                                   initial_value=demo.start_mode.value)
            gui.add_markdown(KEYS_HELP)
            with gui.add_folder("Saved demonstrations"):
                self.gui_saved_counts = gui.add_markdown("")
                self.gui_saved_pick = gui.add_dropdown("Saved file", ["(none)"])
                self.gui_saved_download = gui.add_button("Download", icon=viser.Icon.DOWNLOAD)
                self.gui_saved_delete = gui.add_button("Delete", color="red",
                                                       icon=viser.Icon.TRASH)
                self.gui_saved_upload = gui.add_upload_button(
                    "Upload demonstration", icon=viser.Icon.UPLOAD, mime_type="*/*")

        # ------------------------------------------------------------------ Train
        with self.gui_tabs.add_tab("Train", viser.Icon.CHART_LINE):
            self.gui_train_scenario = gui.add_dropdown("Models of", names,
                                                       initial_value=demo.scenario.name)
            self.gui_train_steps = tuple(
                gui.add_checkbox(f"N={n}", n in self.state.trainer.steps()) for n in range(1, 6)
            )
            self.gui_train_pause = gui.add_checkbox("Pause training", False)
            self.gui_train_more = gui.add_button("Train more", icon=viser.Icon.PLAYER_PLAY)
            self.gui_train_status = gui.add_markdown("")
            self.gui_train_plots = tuple(self._add_plot(gui, n) for n in range(1, 6))

        # ------------------------------------------------------------------ Compare
        compare = self.session.compare
        with self.gui_tabs.add_tab("Compare", viser.Icon.LAYOUT_COLUMNS):
            self.gui_cmp_image = gui.add_image(self._compare_image(), format="png")
            self.gui_cmp_replay = gui.add_button_group("Replay", REPLAY_PAUSED)
            self.gui_cmp_speed = gui.add_slider("Speed (ticks/s)", min=1, max=30, step=1,
                                                initial_value=int(compare.speed))
            self.gui_cmp_left = gui.add_dropdown("Left", policy_labels,
                                                 initial_value=compare.keys[0].label)
            self.gui_cmp_right = gui.add_dropdown("Right", policy_labels,
                                                  initial_value=compare.keys[1].label)
            self.gui_cmp_scenario = gui.add_dropdown("Scenario", names,
                                                     initial_value=compare.scenario.name)
            self.gui_cmp_start = gui.add_dropdown("Start", [m.value for m in StartMode],
                                                  initial_value=compare.start_mode.value)
            self.gui_cmp_summary = gui.add_markdown("")

        # ------------------------------------------------------------------ Correct
        correct = self.session.correct
        with self.gui_tabs.add_tab("Correct", viser.Icon.PENCIL):
            self.gui_cor_image = gui.add_image(self._correct_image(), format="png")
            self.gui_cor_status = gui.add_markdown("")
            self.gui_cor_drive = gui.add_button_group("Drive", DRIVE_PAUSED)
            self.gui_cor_take = gui.add_button("Take over", color="orange",
                                               icon=viser.Icon.HAND_STOP)
            self.gui_cor_commands = gui.add_button_group("Command ",
                                                         [_label(c) for c in COMMANDS])
            self.gui_cor_yours = gui.add_button_group("Yours", ("Undo correction", "Hand back"))
            self.gui_cor_model = gui.add_dropdown(
                "Model", [k.label for k in self.state.policy_keys() if k.kind is PolicyKind.LEARCH],
                initial_value=correct.key.label)
            self.gui_cor_scenario = gui.add_dropdown("Scenario", names,
                                                     initial_value=correct.scenario.name)
            self.gui_cor_start = gui.add_dropdown("Start", [m.value for m in StartMode],
                                                  initial_value=correct.start_mode.value)
            gui.add_markdown(
                "The model drives; pause it at any tick with **Take over**, drive with the "
                "command buttons or keys, then **Hand back**. Your stretch, with the ticks "
                "before it, is saved as a `correction` demonstration and joins training; "
                "the page then shows the retrained model's command at the take-over tick. "
                "A correction shorter than the model's N is extended by the model's own next "
                "commands to N commands (the model needs N demonstrated commands to learn from "
                "one tick). A correction weighs as many demonstrations of its stretch, and the "
                "model retrains until it takes your command there (or gives up after a few "
                "batches and says so).")

        self.gui_keys = tuple(
            gui.add_command(f"{_label(c)} ({HOTKEYS[c]})", hotkey=HOTKEYS[c]) for c in COMMANDS
        )
        self.gui_key_undo = gui.add_command("Undo (U)", hotkey="U")
        self._wire()
        self.redraw_all()

    # ------------------------------------------------------------------ wiring

    def _wire(self) -> None:
        demo, compare, correct = (self.session.demonstrate, self.session.compare,
                                  self.session.correct)
        @self.gui_demo_commands.on_click
        @self.ordered
        def _(event: viser.GuiEvent) -> None:
            self.attempt(demo.command, event.target.value.lower())
            self.draw_demonstrate()
            self.announce_end()

        @self.gui_cor_commands.on_click

        @self.ordered
        def _(event: viser.GuiEvent) -> None:
            self.attempt(correct.command, event.target.value.lower())
            self.draw_correct()

        for command, key in zip(COMMANDS, self.gui_keys):
            @key.on_trigger
            @self.ordered
            def _(_, command=command) -> None:
                self.attempt(self.session.key_command, command)
                self.draw_demonstrate()
                self.draw_correct()
                self.announce_end()

        @self.gui_key_undo.on_trigger

        @self.ordered
        def _(_) -> None:
            self.attempt(self.session.key_undo)
            self.draw_demonstrate()
            self.draw_correct()

        @self.gui_demo_undo.on_click

        @self.ordered
        def _(_) -> None:
            self.attempt(demo.undo)
            self.draw_demonstrate()

        @self.gui_demo_finish.on_click

        @self.ordered
        def _(_) -> None:
            entry = self.attempt(demo.finish)
            if entry is not None:
                self.notify("Saved", f"{entry.name} ({len(entry.demo)} commands) joins training.")
            self.draw_demonstrate()
            self.draw_saved()

        @self.gui_demo_discard.on_click

        @self.ordered
        def _(_) -> None:
            self.attempt(demo.discard)
            self.draw_demonstrate()

        @self.gui_demo_scenario.on_update

        @self.ordered
        def _(_) -> None:
            self.attempt(demo.set_scenario, self.gui_demo_scenario.value)
            self.draw_demonstrate()

        @self.gui_demo_start.on_update

        @self.ordered
        def _(_) -> None:
            self.attempt(demo.set_start_mode, StartMode(self.gui_demo_start.value))
            self.draw_demonstrate()

        @self.gui_saved_download.on_click

        @self.ordered
        def _(event: viser.GuiEvent) -> None:
            data = self.attempt(self.state.read, self.gui_saved_pick.value)
            if data is not None:
                self.client.send_file_download(self.gui_saved_pick.value, data,
                                               save_immediately=True)

        @self.gui_saved_delete.on_click

        @self.ordered
        def _(_) -> None:
            self.attempt(self.state.delete, self.gui_saved_pick.value)
            self.draw_saved()

        @self.gui_saved_upload.on_upload

        @self.ordered
        def _(_) -> None:
            upload = self.gui_saved_upload.value
            entry = self.attempt(self.state.upload, upload.name, upload.content)
            if entry is not None:
                self.notify("Uploaded", f"{upload.name} saved as {entry.name}; it joins training.")
            self.draw_saved()

        for n, checkbox in zip(range(1, 6), self.gui_train_steps):
            @checkbox.on_update
            @self.ordered
            def _(_) -> None:
                self.attempt(self.state.trainer.set_steps, self._checked_steps())
                self.draw_train()

        @self.gui_train_pause.on_update

        @self.ordered
        def _(_) -> None:
            self.state.trainer.set_paused(self.gui_train_pause.value)
            self.draw_train()

        @self.gui_train_more.on_click

        @self.ordered
        def _(_) -> None:
            self.state.trainer.train_more(self.gui_train_scenario.value)
            self.draw_train()

        @self.gui_train_scenario.on_update

        @self.ordered
        def _(_) -> None:
            self.draw_train()

        @self.gui_cmp_replay.on_click

        @self.ordered
        def _(event: viser.GuiEvent) -> None:
            self.attempt(_REPLAY_ACTIONS[event.target.value], compare)
            self.draw_compare()

        @self.gui_cmp_speed.on_update

        @self.ordered
        def _(_) -> None:
            compare.speed = float(self.gui_cmp_speed.value)
            correct.speed = float(self.gui_cmp_speed.value)

        @self.gui_cmp_left.on_update

        @self.ordered
        def _(_) -> None:
            self.attempt(compare.set_policy, 0, PolicyKey.parse(self.gui_cmp_left.value))
            self.draw_compare()

        @self.gui_cmp_right.on_update

        @self.ordered
        def _(_) -> None:
            self.attempt(compare.set_policy, 1, PolicyKey.parse(self.gui_cmp_right.value))
            self.draw_compare()

        @self.gui_cmp_scenario.on_update

        @self.ordered
        def _(_) -> None:
            self.attempt(compare.set_scenario, self.gui_cmp_scenario.value)
            self.draw_compare()

        @self.gui_cmp_start.on_update

        @self.ordered
        def _(_) -> None:
            self.attempt(compare.set_start_mode, StartMode(self.gui_cmp_start.value))
            self.draw_compare()

        @self.gui_cor_drive.on_click

        @self.ordered
        def _(event: viser.GuiEvent) -> None:
            self.attempt(_DRIVE_ACTIONS[event.target.value], correct)
            self.draw_correct()

        @self.gui_cor_take.on_click

        @self.ordered
        def _(_) -> None:
            self.attempt(correct.take_over)
            self.draw_correct()

        @self.gui_cor_yours.on_click

        @self.ordered
        def _(event: viser.GuiEvent) -> None:
            self.attempt(_YOURS_ACTIONS[event.target.value], correct)
            self.draw_correct()
            self.draw_saved()

        @self.gui_cor_model.on_update

        @self.ordered
        def _(_) -> None:
            self.attempt(correct.set_model, PolicyKey.parse(self.gui_cor_model.value))
            self.draw_correct()

        @self.gui_cor_scenario.on_update

        @self.ordered
        def _(_) -> None:
            self.attempt(correct.set_scenario, self.gui_cor_scenario.value)
            self.draw_correct()

        @self.gui_cor_start.on_update

        @self.ordered
        def _(_) -> None:
            self.attempt(correct.set_start_mode, StartMode(self.gui_cor_start.value))
            self.draw_correct()

    # ------------------------------------------------------------------ helpers

    def ordered(self, handler: Callable) -> Callable:
        """Run ``handler`` on this tab's input thread, in the order the events arrived.

        viser runs plain callbacks in a thread pool, so two quick presses (a click, then a
        key) could run in either order and record the commands swapped. A coroutine callback
        runs on viser's event loop in message order: it only queues the event.
        """

        async def enqueue(event) -> None:
            self._inbox.put((handler, event))

        return enqueue

    def _work(self) -> None:
        while True:
            item = self._inbox.get()
            if item is None:
                return
            handler, event = item
            try:
                handler(event)
            except Exception:  # one failed action must not stop this tab's later ones
                traceback.print_exc()

    def close(self) -> None:
        """The tab has gone: stop its input thread once the queued events have run."""
        self._inbox.put(None)

    def attempt(self, action: Callable, *args):
        """Run a Session action; a refused one becomes a notification (nothing changed)."""
        try:
            return action(*args)
        except AppError as error:
            title = "Upload refused" if isinstance(error, UploadError) else "Refused"
            self.notify(title, str(error), color="red")
        except UserError as error:  # a user mistake caught by the library, e.g. a bad start
            self.notify("Refused", str(error), color="red")
        return None

    def announce_end(self) -> None:
        """Once per episode, when it has ended by itself: ask to save or discard."""
        demo = self.session.demonstrate
        if demo.phase is DemoPhase.ENDED and not self._announced:
            self._announced = True
            outcome = "reached the last waypoint" if demo.world.done else "reached the horizon"
            self.notify("Episode over", f"The robot {outcome}. Finish saves it, Discard drops it.",
                        color="green" if demo.world.done else "yellow")
        elif demo.phase is not DemoPhase.ENDED:
            self._announced = False

    def notify(self, title: str, body: str, color: str = "blue") -> None:
        self.client.add_notification(title, body, color=color, auto_close_seconds=6)

    def _checked_steps(self) -> list[int]:
        return [n for n, box in zip(range(1, 6), self.gui_train_steps) if box.value]

    def _add_plot(self, gui, n: int):
        empty = (np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))
        return gui.add_uplot(
            data=empty,
            series=(
                viser.uplot.Series(label="iteration"),
                *(viser.uplot.Series(label=label, stroke=colour, width=2)
                  for label, colour in CURVES),
            ),
            title=f"N={n}: the paper's three errors per iteration",
            scales={"x": viser.uplot.Scale(time=False, auto=True),
                    "y": viser.uplot.Scale(range=(0.0, 1.0))},
            legend=viser.uplot.Legend(show=True),
            aspect=4.0,
            visible=n in self.state.trainer.steps(),
        )

    # ------------------------------------------------------------------ images

    def _demo_image(self) -> np.ndarray:
        demo = self.session.demonstrate
        with demo._lock:
            world = demo.world
            trail = [w.robot for w in demo.worlds[:-1]]
            note = "episode over" if demo.phase is DemoPhase.ENDED else ""
        return render.render_world(world, title="Demonstrate", trail=trail, note=note)

    def _compare_image(self) -> np.ndarray:
        compare = self.session.compare
        with compare._lock:
            images = []
            for side in compare.sides:
                if side.policy is None and not side.error:
                    note = "no model yet"
                else:
                    note = "failed" if side.error else ""
                images.append(render.render_world(
                    side.worlds[-1], title=side.key.label, note=note,
                    trail=[w.robot for w in side.worlds[:-1]], cell=_compare_cell(side)))
        return render.side_by_side(images)

    def _correct_image(self) -> np.ndarray:
        correct = self.session.correct
        with correct._lock:
            note = correct.phase.value
            worlds = correct.worlds
            return render.render_world(worlds[-1], title=f"Correct {correct.key.label}",
                                       note=note, trail=[w.robot for w in worlds[:-1]])

    # ------------------------------------------------------------------ redraws

    def redraw_all(self) -> None:
        self.draw_demonstrate()
        self.draw_saved()
        self.draw_train()
        self.draw_compare()
        self.draw_correct()

    def draw_demonstrate(self) -> None:
        demo = self.session.demonstrate
        with self._draw_lock, self.client.atomic():
            self.gui_demo_image.image = self._demo_image()
            world = demo.world
            labels = tuple(_label(c) for c in demo.scenario.commands)
            if tuple(self.gui_demo_commands.options) != labels:
                self.gui_demo_commands.options = labels
            if demo.phase is DemoPhase.ENDED:
                outcome = "reached the last waypoint" if world.done else "reached the horizon"
                text = (f"**Episode over: the robot {outcome}.** Press **Finish** to save it "
                        f"or **Discard** to drop it.")
            else:
                text = (f"Recording on **{demo.scenario.name}** from {list(demo.start)}: tick "
                        f"{world.tick}, {len(demo.commands)} command(s). "
                        f"{demo.scenario.description}")
            self.gui_demo_status.content = text

    def draw_saved(self) -> None:
        with self._draw_lock, self.client.atomic():
            self._data_version = self.state.version
            counts = self.state.counts()
            entries = self.state.entries()
            lines = [markdown_table(["scenario", "source", "count"],
                                    [(s, k, c) for (s, k), c in counts.items()])]
            if not counts:
                lines = ["No saved demonstrations yet."]
            if self.state.warnings:
                lines += ["", *(f"- skipped: {w}" for w in self.state.warnings)]
            self.gui_saved_counts.content = "\n".join(lines)
            names = [e.name for e in entries] or ["(none)"]
            current = self.gui_saved_pick.value
            self.gui_saved_pick.options = names
            self.gui_saved_pick.value = current if current in names else names[-1]

    def draw_train(self) -> None:
        trainer = self.state.trainer
        with self._draw_lock, self.client.atomic():
            self._train_version = trainer.version
            scenario = self.gui_train_scenario.value
            statuses = trainer.status(scenario)
            steps = trainer.steps()
            for n, box in zip(range(1, 6), self.gui_train_steps):
                box.value = n in steps
            self.gui_train_pause.value = trainer.paused()
            by_n = {s.n: s for s in statuses}
            for n, plot in zip(range(1, 6), self.gui_train_plots):
                plot.visible = n in steps
                if n in by_n:
                    plot.data = _curves(by_n[n])
            self.gui_train_status.content = _train_status(scenario, statuses, trainer.paused())

    def draw_compare(self) -> None:
        compare = self.session.compare
        with self._draw_lock, self.client.atomic():
            self.gui_cmp_image.image = self._compare_image()
            options = REPLAY_PLAYING if compare.play is Play.PLAYING else REPLAY_PAUSED
            if tuple(self.gui_cmp_replay.options) != options:
                self.gui_cmp_replay.options = options
            self.gui_cmp_summary.content = compare.summary()

    def draw_correct(self) -> None:
        correct = self.session.correct
        with self._draw_lock, self.client.atomic():
            self.gui_cor_image.image = self._correct_image()
            options = DRIVE_PLAYING if correct.play is Play.PLAYING else DRIVE_PAUSED
            if tuple(self.gui_cor_drive.options) != options:
                self.gui_cor_drive.options = options
            taken = correct.phase is CorrectPhase.TAKEN_OVER
            labels = tuple(_label(c) for c in correct.scenario.commands)
            if tuple(self.gui_cor_commands.options) != labels:
                self.gui_cor_commands.options = labels
            self.gui_cor_take.disabled = taken or correct.phase is CorrectPhase.RETRAINING
            lines = [f"**{correct.phase.value.capitalize()}** at tick {correct.world.tick}."]
            if correct.message:
                lines.append(correct.message)
            if correct.retrained is not None:
                r = correct.retrained
                after = r.after if r.after is not None else "(retraining...)"
                lines.append(markdown_table(["at tick", "you", "model before", "model after"],
                                            [(r.tick, r.human, r.before, after)]))
            self.gui_cor_status.content = "\n\n".join(lines)

    # ------------------------------------------------------------------ ticker

    def tick(self, now: float) -> None:
        """Called by the server's ticker a few times per second: replays, plots, lists."""
        compare_changed, correct_changed = self.session.advance(now)
        trainer = self.state.trainer
        if trainer.version != self._train_version:
            self.draw_train()
            if self.session.compare.refresh_missing():
                compare_changed = True
            if self.session.correct.refresh_missing():
                correct_changed = True
            self._refresh_policy_options()
        if compare_changed:
            self.draw_compare()
        if correct_changed:
            self.draw_correct()
        if self.state.version != self._data_version:
            self.draw_saved()

    def _refresh_policy_options(self) -> None:
        labels = [key.label for key in self.state.policy_keys()]
        learch_labels = [label for label in labels if label.startswith("LEARCH")]
        with self._draw_lock, self.client.atomic():
            for dropdown, options in ((self.gui_cmp_left, labels), (self.gui_cmp_right, labels),
                                      (self.gui_cor_model, learch_labels)):
                if tuple(dropdown.options) != tuple(options):
                    value = dropdown.value
                    dropdown.options = options
                    if value in options:
                        dropdown.value = value


def _compare_cell(side) -> int:
    scenario = side.worlds[0].scenario
    return max(10, min(render.default_cell(scenario.width, scenario.height), 540 // max(
        scenario.width, scenario.height)))


def _curves(status: SlotStatus) -> tuple[np.ndarray, ...]:
    history = status.history
    x = np.arange(1, len(history) + 1, dtype=float)
    columns = []
    for field in ("classifier_error", "error_with_loss", "error_without_loss"):
        values, last = [], 0.0
        for record in history:
            value = record.get(field)
            last = float(value) if value is not None else last
            values.append(last)
        columns.append(np.asarray(values, dtype=float))
    return (x, *columns)


def _train_status(scenario: str, statuses: list[SlotStatus], paused: bool) -> str:
    head = f"**Models of {scenario}**" + (" — training paused" if paused else "")
    rows = []
    for s in statuses:
        per = f"{s.seconds_per_iteration:.2f}" if s.seconds_per_iteration is not None else "-"
        state = s.error or ("training" if s.busy else ("queued" if s.budget or s.pending
                                                       else "idle"))
        rows.append((s.n, s.iterations, s.instances, per, s.demonstrations, s.pending, state))
    table = markdown_table(["N", "iterations", "instances", "s / iteration", "demos",
                            "waiting", "state"], rows)
    return "\n".join([head, "", table])


REPLAY_PAUSED = ("Play", "Step", "Reset")
REPLAY_PLAYING = ("Pause", "Step", "Reset")
DRIVE_PAUSED = ("Play model", "Step model", "Reset episode")
DRIVE_PLAYING = ("Pause model", "Step model", "Reset episode")
_REPLAY_ACTIONS = {
    "Play": CompareEpisode.toggle_play,
    "Pause": CompareEpisode.toggle_play,
    "Step": CompareEpisode.step,
    "Reset": CompareEpisode.reset,
}
"""Button-group options (labels shown on the page) to episode methods."""
_DRIVE_ACTIONS = {
    "Play model": CorrectEpisode.toggle_play,
    "Pause model": CorrectEpisode.toggle_play,
    "Step model": CorrectEpisode.step,
    "Reset episode": CorrectEpisode.reset,
}
_YOURS_ACTIONS = {
    "Undo correction": CorrectEpisode.undo,
    "Hand back": CorrectEpisode.hand_back,
}
