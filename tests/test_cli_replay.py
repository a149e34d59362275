"""``learch-nav replay``: two policies side by side from one start, written as GIF or MP4 with
one frame per tick played (learch.commands.replay, learch.render.movie)."""

from __future__ import annotations

import pytest

from learch.cli import main
from learch.core.scenario import load_scenario
from learch.core.world import initial_world
from learch.evaluation.episodes import rollout_policy
from learch.expert.demonstrator import Demonstrator
from learch.learn import Learch

SCENARIO = "trap"


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    scenario = load_scenario(SCENARIO)
    demos = [Demonstrator().demonstrate(scenario, start=s, seed=i)
             for i, s in enumerate(scenario.starts[:3])]
    path = tmp_path_factory.mktemp("models") / "learch-N2.json"
    Learch(n_steps=2, n_iter=3).fit(demos).save(path)
    return path


def read_frames(path):
    import imageio.v3 as iio

    return iio.imread(path, index=None)


def test_gif_has_one_frame_per_tick_played(model_file, tmp_path, capsys):
    out = tmp_path / "movies" / "trap.gif"
    assert main(["replay", "--left", "demonstrator", "--right", str(model_file),
                 "--scenario", SCENARIO, "--start", "3,8", "--out", str(out)]) == 0
    assert out.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    scenario = load_scenario(SCENARIO)
    expert = rollout_policy(Demonstrator(), scenario, start=(3, 8))
    model = rollout_policy(Learch.load(model_file), scenario, start=(3, 8))
    ticks = max(expert.ticks, model.ticks)
    frames = read_frames(out)
    assert frames.shape[0] == ticks + 1  # tick 0, then one per tick played
    assert f"{ticks + 1} frames" in capsys.readouterr().out
    assert sorted(p.name for p in out.parent.iterdir()) == ["trap.gif"]  # written atomically


def test_mp4_is_a_video_of_the_same_frames(model_file, tmp_path):
    out = tmp_path / "trap.mp4"
    assert main(["replay", "--left", str(model_file), "--right", str(model_file),
                 "--scenario", SCENARIO, "--max-ticks", "5", "--out", str(out)]) == 0
    data = out.read_bytes()
    assert data[4:8] == b"ftyp"
    import imageio

    with imageio.get_reader(out) as reader:
        assert reader.count_frames() == 6
        first = reader.get_data(0)
    world = initial_world(load_scenario(SCENARIO))
    assert first.shape[0] >= 2 and first.shape[1] > 2 * world.scenario.width


def test_plans_are_drawn_unless_asked_not_to(model_file, tmp_path):
    from learch.render.overlays import PLAN_ROBOT

    with_plan, without = tmp_path / "a.gif", tmp_path / "b.gif"
    common = ["replay", "--left", str(model_file), "--right", "demonstrator", "--scenario",
              SCENARIO, "--max-ticks", "2"]
    assert main(common + ["--out", str(with_plan)]) == 0
    assert main(common + ["--out", str(without), "--no-plan"]) == 0
    import numpy as np

    def plan_pixels(path):
        frame = read_frames(path)[0].astype(int)
        return int((np.abs(frame - np.array(PLAN_ROBOT)).sum(axis=2) < 30).sum())

    assert plan_pixels(with_plan) > 20 and plan_pixels(without) == 0


@pytest.mark.parametrize("args, message", [
    (["--out", "x.avi"], "ending in .gif or .mp4"),
    (["--out", "x.gif", "--start", "1,4"], "not a free cell"),
    (["--out", "x.gif", "--fps", "0"], "--fps"),
    (["--out", "x.gif", "--right", "baseline"], "--demos"),
    (["--out", "x.gif", "--right", "missing.json"], "no such file"),
])
def test_bad_arguments_are_one_line_errors(tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    base = {"--left": "demonstrator", "--right": "demonstrator", "--scenario": SCENARIO}
    for i in range(0, len(args), 2):
        base[args[i]] = args[i + 1]
    argv = ["replay"] + [v for pair in base.items() for v in pair]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
