"""Matplotlib figures of the reproduction (paper Figs. 1-5, 7, 8, 10, 11).

matplotlib is the optional extra ``plots``; it is imported only when a figure is drawn, with
the non-interactive Agg backend. Worlds are drawn from :class:`learch.core.world.World` alone, in
the paper's colours: white free cells, black obstacles, the robot cyan, moving agents as
triangles pointing to their next move (squares when they stay), waypoints yellow and numbered.
Every function writes one PNG atomically and returns its path.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Sequence

from learch.core.fileio import write_atomic
from learch.core.errors import UserError
from learch.core.world import DELTAS, World

AGENT_COLOURS = ("#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
                 "#7f7f7f", "#bcbd22", "#1f77b4", "#17becf")
ROBOT_COLOUR = "#00d0e0"
WAYPOINT_COLOUR = "#ffe680"
ARROWS = {"up": "\u2191", "left": "\u2190", "right": "\u2192", "down": "\u2193", "stop": "S"}
DPI = 110


class PlotsUnavailable(UserError):
    """matplotlib is not installed."""


def _pyplot():
    try:
        import matplotlib
    except ModuleNotFoundError:
        raise PlotsUnavailable(
            "matplotlib is not installed (a dependency of learch-nav): "
            "pip install 'matplotlib>=3.7'"
        ) from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (temporary file, then rename)."""
    path = Path(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight")
    _pyplot().close(fig)
    return write_atomic(path, buffer.getvalue())


# --------------------------------------------------------------------------------------------
# Curves


Series = tuple[str, Sequence[dict], str]
"""A line: its label, the per-iteration rows (``IterationRecord`` fields) and the field drawn."""


def plot_curves(panels: Sequence[tuple[str, Sequence[Series]]], path: Path, *, title: str,
                ylabel: str, colours: Sequence[str] | None = None) -> Path:
    """Per-iteration curves, one panel per ``(panel title, series)``; y from 0."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(panels), squeeze=False, sharey=True,
                             figsize=(0.6 + 5.2 * len(panels), 3.8))
    for ax, (panel_title, series) in zip(axes[0], panels):
        for i, (label, rows, field) in enumerate(series):
            points = [(r["iteration"], r[field]) for r in rows if r.get(field) is not None]
            colour = (colours or AGENT_COLOURS)[i % len(colours or AGENT_COLOURS)]
            ax.plot([p[0] for p in points], [p[1] for p in points], color=colour,
                    marker=".", label=label)
        ax.set_xlabel("training iteration")
        ax.set_title(panel_title, fontsize=9)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel(ylabel)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


# --------------------------------------------------------------------------------------------
# Worlds


def draw_world(ax, world: World, *, path: Sequence[tuple[int, int]] = (),
               title: str | None = None, window: bool = False) -> None:
    """Draw ``world`` on ``ax``: map, waypoints, agents with their next move, the robot.

    ``path`` (robot cells) is drawn as a line; ``window`` outlines the 5x5 perception window.
    """
    from matplotlib.patches import Polygon, Rectangle

    scenario = world.scenario
    width, height = scenario.width, scenario.height
    for y in range(height):
        for x in range(width):
            colour = "black" if scenario.obstacles[y, x] else "white"
            ax.add_patch(Rectangle((x, y), 1, 1, facecolor=colour, edgecolor="#cccccc",
                                   linewidth=0.5))
    for i, (x, y) in enumerate(scenario.waypoints):
        active = i == world.waypoint_index
        ax.add_patch(Rectangle((x, y), 1, 1, facecolor=WAYPOINT_COLOUR,
                               edgecolor="#d08000" if active else "#cccccc",
                               linewidth=2 if active else 0.5))
        if len(scenario.waypoints) > 1:
            ax.text(x + 0.5, y + 0.5, str(i + 1), ha="center", va="center", fontsize=7)
    if len(path) > 1:
        ax.plot([p[0] + 0.5 for p in path], [p[1] + 0.5 for p in path], color=ROBOT_COLOUR,
                linewidth=2, alpha=0.8, zorder=3)
    for agent in world.agents:
        x, y = agent.position
        colour = AGENT_COLOURS[agent.index % len(AGENT_COLOURS)]
        if agent.next_move == "stop":
            ax.add_patch(Rectangle((x + 0.2, y + 0.2), 0.6, 0.6, facecolor=colour, zorder=4))
        else:
            dx, dy = DELTAS[agent.next_move]
            cx, cy = x + 0.5, y + 0.5
            tip = (cx + 0.4 * dx, cy + 0.4 * dy)
            left = (cx - 0.35 * dx - 0.35 * dy, cy - 0.35 * dy + 0.35 * dx)
            right = (cx - 0.35 * dx + 0.35 * dy, cy - 0.35 * dy - 0.35 * dx)
            ax.add_patch(Polygon([tip, left, right], closed=True, facecolor=colour, zorder=4))
    rx, ry = world.robot
    ax.add_patch(Rectangle((rx + 0.08, ry + 0.08), 0.84, 0.84, facecolor=ROBOT_COLOUR,
                           edgecolor="red" if world.collided else "#006070",
                           linewidth=2.5 if world.collided else 1, zorder=5))
    if window:
        ax.add_patch(Rectangle((rx - 2, ry - 2), 5, 5, fill=False, edgecolor="#0050a0",
                               linestyle="--", linewidth=1, zorder=6))
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=8)


def plot_strip(worlds: Sequence[World], path: Path, *, title: str, per_row: int = 10,
               max_frames: int = 30) -> Path:
    """The frames ``t = 0, 1, ...`` of a rollout, ``per_row`` to a row (paper Figs. 4-5).

    A rollout longer than ``max_frames`` shows its first ``max_frames - 1`` frames and its last.
    """
    plt = _pyplot()
    frames = list(worlds)
    if len(frames) > max_frames:
        frames = frames[:max_frames - 1] + frames[-1:]
    scenario = frames[0].scenario
    rows = -(-len(frames) // per_row)
    columns = -(-len(frames) // rows)
    cell = 0.3
    fig, axes = plt.subplots(rows, columns, squeeze=False,
                             figsize=(columns * (scenario.width * cell + 0.25),
                                      rows * (scenario.height * cell + 0.75) + 0.4))
    for ax in axes.flat:
        ax.axis("off")
    for ax, world in zip(axes.flat, frames):
        ax.axis("on")
        note = f"t = {world.tick}"
        if world.last_command:
            note += f": {world.last_command}"
        if world.collided:
            note += " HIT"
        if world.done:
            note += " (goal)"
        draw_world(ax, world, title=note)
    fig.suptitle(title, fontsize=9)
    return _save(fig, path)


def plot_policies(scenario_world: World, panels: Sequence[tuple[str, dict]], path: Path,
                  *, reference: dict, title: str) -> Path:
    """Commands per cell, one panel each (paper Fig. 2b-e): arrows, ``S`` for stop.

    A command that differs from ``reference`` (the demonstrator's) is drawn in red.
    """
    from matplotlib.patches import Rectangle

    plt = _pyplot()
    scenario = scenario_world.scenario
    fig, axes = plt.subplots(1, len(panels), squeeze=False,
                             figsize=(1.55 * len(panels), 0.42 * scenario.height + 0.9))
    for ax, (label, commands) in zip(axes[0], panels):
        for y in range(scenario.height):
            for x in range(scenario.width):
                colour = "black" if scenario.obstacles[y, x] else "white"
                if (x, y) in scenario.waypoints:
                    colour = WAYPOINT_COLOUR
                ax.add_patch(Rectangle((x, y), 1, 1, facecolor=colour, edgecolor="#bbbbbb",
                                       linewidth=0.5))
        for (x, y), command in commands.items():
            wrong = reference.get((x, y)) not in (None, command)
            ax.text(x + 0.5, y + 0.5, ARROWS.get(command, "?"), ha="center", va="center",
                    fontsize=12, fontweight="bold" if wrong else "normal",
                    color="#d00000" if wrong else "black")
        ax.set_xlim(0, scenario.width)
        ax.set_ylim(0, scenario.height)
        ax.set_aspect("equal")
        ax.set_xticks([i + 0.5 for i in range(scenario.width)],
                      [str(i) for i in range(scenario.width)], fontsize=6)
        ax.set_yticks([i + 0.5 for i in range(scenario.height)],
                      [str(i) for i in range(scenario.height)], fontsize=6)
        ax.tick_params(length=0)
        ax.set_title(label, fontsize=7)
    fig.suptitle(title, fontsize=9)
    return _save(fig, path)


def plot_behaviour(rows: Sequence[dict], metrics: Sequence[tuple[str, str]],
                   episodes: Sequence[tuple[str, list[World]]], path: Path, *,
                   title: str) -> Path:
    """Bar charts of ``metrics`` (field, label) per policy and test set, then rollouts.

    ``episodes`` are (label, worlds) pairs drawn as the start world with the robot's path.
    """
    plt = _pyplot()
    tests = list(dict.fromkeys(r["test"] for r in rows))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    n_panels = len(metrics) + len(episodes)
    widths = [4.2] * len(metrics) + [
        max(2.3, 2.4 * worlds[0].scenario.width / max(worlds[0].scenario.height, 1))
        for _, worlds in episodes
    ]
    fig, axes = plt.subplots(1, n_panels, squeeze=False, figsize=(sum(widths) + 0.4, 3.6),
                             gridspec_kw={"width_ratios": widths})
    bar = 0.8 / max(len(policies), 1)
    for ax, (field, label) in zip(axes[0], metrics):
        for j, policy in enumerate(policies):
            values = [
                next((r[field] for r in rows if r["policy"] == policy and r["test"] == test), 0)
                for test in tests
            ]
            ax.bar([i + j * bar for i in range(len(tests))], values, width=bar,
                   label=policy, color=AGENT_COLOURS[j % len(AGENT_COLOURS)])
        ax.set_xticks([i + 0.4 - bar / 2 for i in range(len(tests))],
                      [_short(t) for t in tests], fontsize=7)
        ax.set_title(label, fontsize=8)
        top = max([r[field] for r in rows] + [0.0])
        ax.set_ylim(0, top * 1.1 if top > 0 else 1.0)
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(0.0, -0.16), ncol=3,
                      frameon=False)
    for ax, (label, worlds) in zip(axes[0][len(metrics):], episodes):
        last = worlds[-1]
        outcome = "reached" if last.done else ("stuck" if _frozen(worlds) else "timed out")
        draw_world(ax, worlds[0], path=[w.robot for w in worlds],
                   title=f"{label}: {outcome}\n{last.collisions} collisions, {last.tick} ticks")
    fig.suptitle(title, fontsize=9)
    return _save(fig, path)


def _short(test: str) -> str:
    """A test set's name on two short lines, for axis labels."""
    if test.startswith("complex-heldout-"):
        return "complex\n" + test.removeprefix("complex-heldout-")
    if "held-out starts" in test:
        return "complex\nstarts"
    return test.replace("-", "-\n", 1) if len(test) > 8 else test


def _frozen(worlds: Sequence[World], k: int = 5) -> bool:
    return len(worlds) > k and len({w.robot for w in worlds[-k - 1:]}) == 1
