"""``learch-nav show --png FILE``: the app's rendering of a world, written from the command
line (learch.render.image through learch.commands.show)."""

from __future__ import annotations

import io
import os

import numpy as np
import pytest
from PIL import Image

from learch.cli import main
from learch.core.scenario import load_scenario
from learch.core.world import initial_world, rollout
from learch.render.image import render_world, to_png


def read_png(path) -> np.ndarray:
    with Image.open(path) as image:
        assert image.format == "PNG" and image.mode == "RGB"
        return np.asarray(image)


@pytest.mark.parametrize("flag", ["--ticks", "--tick"])
def test_png_is_the_rendered_world_after_k_ticks(tmp_path, capsys, flag):
    path = tmp_path / "out" / "trap.png"  # the folder is created
    assert main(["show", "--scenario", "trap", flag, "3", "--png", str(path)]) == 0
    out, err = capsys.readouterr()
    assert err == "" and str(path) in out and "#" not in out  # no ASCII picture
    world = rollout(initial_world(load_scenario("trap")), ["stop"] * 3)[-1]
    assert np.array_equal(read_png(path), render_world(world))
    start = render_world(initial_world(load_scenario("trap")))
    assert not np.array_equal(read_png(path), start)  # tick 3, not the start
    assert sorted(os.listdir(path.parent)) == ["trap.png"]  # no temporary file left


def test_png_replaces_an_existing_file(tmp_path, capsys):
    path = tmp_path / "world.png"
    path.write_bytes(b"old")
    assert main(["show", "--scenario", "simple-dynamic", "--png", str(path)]) == 0
    capsys.readouterr()
    world = initial_world(load_scenario("simple-dynamic"))
    assert np.array_equal(read_png(path), render_world(world))


def test_to_png_round_trips_pixels():
    image = np.zeros((4, 6, 3), np.uint8)
    image[1, 2] = (10, 200, 30)
    with Image.open(io.BytesIO(to_png(image))) as decoded:
        assert np.array_equal(np.asarray(decoded), image)
    with pytest.raises(ValueError, match="RGB"):
        to_png(np.zeros((4, 6), np.uint8))


def _unwritable(tmp_path):
    """A .png path whose folder refuses new files: read-only, or /proc for root."""
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o500)
    if os.access(folder, os.W_OK):  # root writes anywhere but in /proc
        folder.chmod(0o700)
        if not os.path.isdir("/proc/self"):
            pytest.skip("no folder that refuses new files here")
        return "/proc/learch-nav-test.png"
    return folder / "world.png"


@pytest.mark.parametrize("where, message", [
    ("folder", "is a folder"),
    ("under-a-file", "is not a folder"),
    ("not-png", "ending in .png"),
    ("unwritable", "cannot write"),
])
def test_bad_png_path_is_one_line_and_status_2(tmp_path, capsys, where, message):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    (tmp_path / "pictures.png").mkdir()
    path = {
        "folder": lambda: tmp_path / "pictures.png",
        "under-a-file": lambda: blocker / "world.png",
        "not-png": lambda: tmp_path / "world.jpg",
        "unwritable": lambda: _unwritable(tmp_path),
    }[where]()
    try:
        code = main(["show", "--scenario", "trap", "--png", str(path)])
    finally:
        if (tmp_path / "read-only").exists():
            (tmp_path / "read-only").chmod(0o700)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and out == ""
    assert len(lines) == 1 and lines[0].startswith("learch-nav: error: --png: ")
    assert message in lines[0] and str(path) in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["a-file", "pictures.png"] + (["read-only"] if where == "unwritable" else []))
    assert list((tmp_path / "pictures.png").iterdir()) == []
