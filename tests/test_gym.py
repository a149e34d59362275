"""The Gymnasium environment (learch.gym; docs/gym.md): API conformance, masks, perception,
rewards and episode ends, rendering, and a trained Learch model driving it."""

from __future__ import annotations

import importlib
import re
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import learch.gym  # noqa: E402
from gymnasium.error import ResetNeeded  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from learch import Demonstrator, Learch, load_scenario  # noqa: E402
from learch.core.scenario import bundled_names, parse_scenario  # noqa: E402
from learch.core.world import (  # noqa: E402
    COMMANDS, InvalidCommand, InvalidStart, initial_world, step, valid_commands,
)
from learch.evaluation import rollout_policy  # noqa: E402
from learch.gym import LearchNavEnv, Rewards, env_id, make_env  # noqa: E402
from learch.learn.features import Featurizer  # noqa: E402
from learch.render.image import layout_for, render_world  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

# A 5x2 strip: waypoints at (2, 0) and (4, 0); an agent that never moves stands at (3, 0).
STRIP = """
name: strip
map: |
  .....
  .....
robot: [0, 0]
waypoints: [[2, 0], [4, 0]]
horizon: 6
agents:
  - name: post
    start: [3, 0]
    motion: {type: script, moves: ""}
"""
# Exact integer rewards, so sums compare exactly.
INTEGRAL = Rewards(waypoint=10.0, collision=-100.0, tick=-1.0, invalid=-1000.0)


def strip_env(**kwargs) -> LearchNavEnv:
    return LearchNavEnv(parse_scenario(STRIP, source="strip.yaml"), **kwargs)


def random_masked_episode(env, seed: int, steps: int | None = None):
    """(observations, infos) of a random episode that keeps to the valid actions."""
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    observations, infos = [obs], [info]
    terminated = truncated = False
    while not (terminated or truncated) and (steps is None or len(infos) <= steps):
        action = env.action_space.sample(mask=info["action_mask"])
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        infos.append(info)
    return observations, infos


# --------------------------------------------------------------------------------------------
# Registration


def test_every_bundled_scenario_has_an_id():
    names = bundled_names()
    assert len(names) >= 9
    for name in names:
        spec = gymnasium.spec(env_id(name))
        assert spec.id == f"learch-nav/{name}-v0"
        assert spec.kwargs == {"scenario": name}
        env = gymnasium.make(spec.id)
        assert env.unwrapped.scenario.name == name
        assert env.unwrapped.commands == load_scenario(name).commands


def test_registration_is_idempotent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        importlib.reload(learch.gym)
        ids = learch.gym.register_envs()
        learch.gym.register_envs()
    assert ids == [env_id(name) for name in bundled_names()]
    assert gymnasium.make("learch-nav/complex-v0").unwrapped.scenario.name == "complex"


def test_any_scenario_file_makes_an_environment(tmp_path):
    path = tmp_path / "strip.yaml"
    path.write_text(STRIP)
    for env in (make_env(path), make_env(str(path)),
                gymnasium.make(learch.gym.SCENARIO_ID, scenario=str(path))):
        assert env.unwrapped.scenario.name == "strip"
        obs, info = env.reset(seed=0)
        assert info["robot"] == (0, 0)
    scenario = parse_scenario(STRIP)
    env = make_env(scenario, render_mode="ansi")
    assert env.unwrapped.scenario.waypoints == scenario.waypoints
    assert env.unwrapped.render_mode == "ansi"


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="render_mode must be one of rgb_array, ansi"):
        strip_env(render_mode="human")
    with pytest.raises(ValueError, match="invalid_action must be one of stop, raise"):
        strip_env(invalid_action="ignore")
    with pytest.raises(learch.UserError, match="no-such-world: no such scenario"):
        make_env("no-such-world")


# --------------------------------------------------------------------------------------------
# Conformance


@pytest.mark.parametrize("name", bundled_names())
def test_check_env_passes_without_warnings(name):
    env = gymnasium.make(env_id(name), render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


@pytest.mark.parametrize("name", ["complex", "simple-dynamic"])
def test_same_seed_same_episode(name):
    first = random_masked_episode(gymnasium.make(env_id(name)), seed=7, steps=40)
    second = random_masked_episode(gymnasium.make(env_id(name)), seed=7, steps=40)
    assert len(first[0]) == len(second[0]) > 1
    for a, b in zip(first[0], second[0]):
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    for a, b in zip(first[1], second[1]):
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])


def test_the_seed_chooses_the_start_among_the_scenarios_starts():
    env = gymnasium.make("learch-nav/complex-v0")
    scenario = env.unwrapped.scenario
    starts = [env.reset(seed=seed)[1]["robot"] for seed in range(30)]
    assert set(starts) <= set(scenario.starts)
    assert len(set(starts)) > 1
    assert starts == [env.reset(seed=seed)[1]["robot"] for seed in range(30)]


def test_a_seed_starts_where_the_demonstrator_starts_with_that_seed():
    """Both draw from ``scenario.starts`` with a NumPy generator seeded alike, so
    ``reset(seed=s)`` and ``Demonstrator().demonstrate(scenario, seed=s)`` start together."""
    env = gymnasium.make("learch-nav/trap-v0")
    scenario = env.unwrapped.scenario
    for seed in range(5):
        demo = Demonstrator(style="smooth").demonstrate(scenario, seed=seed)
        assert env.reset(seed=seed)[1]["robot"] == demo.start


def test_reset_options_start():
    env = strip_env()
    obs, info = env.reset(seed=1, options={"start": (1, 1)})
    assert info["robot"] == (1, 1) == env.world.robot
    assert env.world == initial_world(env.scenario, (1, 1))
    with pytest.raises(InvalidStart, match=r"strip.yaml: start: cell \[3, 0\] holds agent 'post'"):
        env.reset(options={"start": (3, 0)})
    with pytest.raises(InvalidStart, match=r"is off the map"):
        env.reset(options={"start": (9, 0)})
    with pytest.raises(ValueError, match="unknown reset option 'begin'"):
        env.reset(options={"begin": (0, 0)})


def test_a_start_on_the_last_waypoint_is_refused(scenario_from):
    scenario = scenario_from(
        """
        map: |
          ...
        robot: [0, 0]
        waypoints: [[2, 0]]
        """
    )
    with pytest.raises(InvalidStart, match=r"cell \[2, 0\] is the last waypoint"):
        LearchNavEnv(scenario).reset(options={"start": (2, 0)})


def test_the_world_is_there_only_after_reset():
    env = strip_env()
    with pytest.raises(ResetNeeded):
        env.world
    with pytest.raises(ResetNeeded):
        env.step(0)


# --------------------------------------------------------------------------------------------
# Actions and their mask


@pytest.mark.parametrize("name", ["complex", "simple-static", "gateway-yield"])
def test_the_action_mask_is_valid_commands(name):
    env = gymnasium.make(env_id(name)).unwrapped
    masked_somewhere = False
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        env.action_space.seed(seed)
        terminated = truncated = False
        while True:
            valid = valid_commands(env.world)
            expected = [command in valid for command in env.commands]
            assert info["action_mask"].dtype == np.int8
            assert info["action_mask"].tolist() == [int(v) for v in expected]
            assert env.action_masks().dtype == bool
            assert env.action_masks().tolist() == expected
            masked_somewhere |= not all(expected)
            if terminated or truncated:
                break
            obs, _, terminated, truncated, info = env.step(
                env.action_space.sample(mask=info["action_mask"]))
            assert info["invalid_action"] is False
    assert masked_somewhere


def test_actions_are_the_scenarios_commands_in_order():
    corridor = gymnasium.make("learch-nav/simple-dynamic-v0").unwrapped
    assert corridor.commands == ("up", "left", "stop", "right")
    assert corridor.action_space == gymnasium.spaces.Discrete(4)
    assert corridor.command(3) == "right" and corridor.command_index("stop") == 2
    with pytest.raises(ValueError, match="'down' is not a command of scenario 'simple-dynamic'"):
        corridor.command_index("down")
    with pytest.raises(ValueError, match="action 4 is not in Discrete"):
        corridor.command(4)
    assert strip_env().commands == COMMANDS


def test_an_invalid_action_is_a_penalised_stop():
    env = strip_env(rewards=INTEGRAL)
    obs, info = env.reset(seed=0)
    assert info["action_mask"].tolist() == [1, 0, 1, 1, 0]  # at (0, 0): no left, no down
    before = env.world
    obs, reward, terminated, truncated, info = env.step(env.command_index("left"))
    assert reward == -1.0 - 1000.0
    assert info["invalid_action"] is True and info["command"] == "stop"
    assert env.world == step(before, "stop")
    assert not terminated and not truncated


def test_an_invalid_action_raises_when_asked():
    env = strip_env(invalid_action="raise")
    env.reset(seed=0)
    with pytest.raises(InvalidCommand, match=r"action 4 \('down'\) is not valid at tick 0"):
        env.step(4)


# --------------------------------------------------------------------------------------------
# Observations


@pytest.mark.parametrize("name", ["complex", "simple-dynamic", "gateway-cut-in"])
def test_the_window_is_the_learners_window_feature(name):
    """Along a demonstration (agents in view, open edges in simple-dynamic), the observed
    window equals the learner's ``window`` group of the step that led to the world."""
    scenario = load_scenario(name)
    demo = Demonstrator(style="smooth").demonstrate(scenario, seed=0)
    featurizer = Featurizer(scenario, "window")
    env = LearchNavEnv(scenario)
    obs, _ = env.reset(options={"start": demo.start})
    agents_seen = 0
    worlds = [env.world]
    for command in demo.commands:
        obs, *_ = env.step(env.command_index(command))
        before, after = worlds[-1], env.world
        worlds.append(after)
        expected = featurizer.phi(before, command, after)[:75]
        np.testing.assert_array_equal(obs["window"].reshape(-1), expected)
        agents_seen += int((obs["window"][0] == 1).sum())
    assert agents_seen > 0
    assert worlds[-1].done


def test_window_goal_and_approach_by_hand(scenario_from):
    scenario = scenario_from(
        """
        map: |
          .#...
          .....
          .....
        robot: [1, 1]
        waypoints: [[4, 2]]
        open_edges: [left]
        agents:
          - {name: walker, start: [2, 0], motion: {type: script, moves: U}}
        """
    )
    env = LearchNavEnv(scenario)
    obs, _ = env.reset(seed=0)
    window = obs["window"]
    assert window.shape == (3, 5, 5) and window.dtype == np.int8
    # Rows top (dy = +2) to bottom, columns dx = -2 .. +2; robot at (1, 1) is [2, 2].
    assert window[0].tolist() == [
        [-1, -1, -1, -1, -1],  # y = 3: off the top (closed), also off the left corner
        [0, 0, -1, 0, 0],      # y = 2: x = -1 beyond the open left edge is free; (1, 2) wall
        [0, 0, 0, 0, 0],       # y = 1: the robot's row
        [0, 0, 0, 1, 0],       # y = 0: the walker at (2, 0)
        [-1, -1, -1, -1, -1],  # y = -1: off the bottom (closed)
    ]
    assert window[1, 3, 3] == 0 and window[2, 3, 3] == 1  # the walker's next move: up
    assert int(np.abs(window[1:]).sum()) == 1
    np.testing.assert_array_equal(obs["goal"], np.array([3 / 4, 1 / 2], dtype=np.float32))
    # Geodesic distance 4 from (1, 1): up is the wall (0), right gets closer, left and down
    # farther, stop is 0.
    assert env.commands == COMMANDS
    assert obs["approach"].tolist() == [0, -1, 0, 1, -1]
    assert obs["approach"].dtype == np.int8


def test_approach_follows_the_geodesic_around_a_wall(scenario_from):
    """The waypoint is straight up behind a wall: moving up is a dead end, not progress."""
    scenario = scenario_from(
        """
        map: |
          ...
          ##.
          ...
        robot: [0, 0]
        waypoints: [[0, 2]]
        """
    )
    env = LearchNavEnv(scenario)
    obs, _ = env.reset(seed=0)
    assert obs["goal"].tolist() == [0.0, 1.0]
    assert obs["approach"].tolist() == [0, 0, 0, 1, 0]  # up blocked, only right approaches


# --------------------------------------------------------------------------------------------
# Rewards and episode ends


def test_rewards_waypoints_collision_and_termination():
    env = strip_env(rewards=INTEGRAL)
    obs, info = env.reset(seed=0)
    right = env.command_index("right")
    results = [env.step(right) for _ in range(4)]
    rewards = [r[1] for r in results]
    assert rewards == [-1.0, -1.0 + 10.0, -1.0 - 100.0, -1.0 + 10.0]
    assert [r[2] for r in results] == [False, False, False, True]  # terminated
    assert [r[3] for r in results] == [False] * 4  # truncated
    assert [r[4]["waypoint_index"] for r in results] == [0, 1, 1, 2]
    assert [r[4]["collisions"] for r in results] == [0, 0, 1, 1]
    assert results[-1][4]["action_mask"].tolist() == [0, 0, 1, 0, 0]  # only stop once done
    assert np.all(results[-1][0]["goal"] == 0) and np.all(results[-1][0]["approach"] == 0)
    with pytest.raises(ResetNeeded, match="terminated at tick 4"):
        env.step(right)


def test_default_rewards():
    env = strip_env()
    env.reset(seed=0)
    right = env.command_index("right")
    rewards = [env.step(right)[1] for _ in range(4)]
    assert rewards == pytest.approx([-0.01, 0.99, -1.01, 0.99])
    env.reset(seed=0)
    assert env.step(env.command_index("left"))[1] == pytest.approx(-0.11)


def test_truncation_at_the_horizon():
    env = strip_env(rewards=INTEGRAL)
    env.reset(seed=0)
    stop = env.command_index("stop")
    results = [env.step(stop) for _ in range(6)]  # horizon 6
    assert [r[3] for r in results] == [False] * 5 + [True]
    assert not any(r[2] for r in results)
    assert sum(r[1] for r in results) == -6.0
    assert env.world.timed_out
    with pytest.raises(ResetNeeded, match="truncated at tick 6"):
        env.step(stop)
    obs, info = env.reset(seed=0)  # a new episode
    assert info["tick"] == 0


# --------------------------------------------------------------------------------------------
# Rendering


def test_render_rgb_array_is_the_librarys_picture():
    env = gymnasium.make("learch-nav/complex-v0", render_mode="rgb_array")
    env.reset(seed=0)
    start = env.unwrapped.world.robot
    env.step(env.unwrapped.command_index("stop"))
    frame = env.render()
    scenario = env.unwrapped.scenario
    layout = layout_for(scenario.width, scenario.height)
    assert frame.dtype == np.uint8
    assert frame.shape == (layout.image_height, layout.image_width, 3)
    np.testing.assert_array_equal(frame, render_world(env.unwrapped.world, trail=[start]))


def test_render_ansi_and_none():
    env = strip_env(render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert text.splitlines()[1:] == [".....", "R.1o2"]
    assert strip_env().render() is None


# --------------------------------------------------------------------------------------------
# A trained model drives the environment


@pytest.mark.parametrize("name", ["complex", "simple-dynamic"])
def test_a_learch_model_drives_the_environment_as_rollout_policy_does(name):
    scenario = load_scenario(name)
    demos = [Demonstrator(style="smooth").demonstrate(scenario, seed=s) for s in (0, 1)]
    model = Learch(n_steps=1, n_iter=3, random_state=0).fit(demos)
    env = gymnasium.make(env_id(name))
    obs, info = env.reset(seed=0)
    start = info["robot"]
    commands, collisions = [], []
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(env.unwrapped.policy_action(model))
        assert info["invalid_action"] is False
        commands.append(info["command"])
        collisions.append(info["collisions"])
    episode = rollout_policy(model, scenario, start=start)
    assert tuple(commands) == episode.commands
    assert terminated == episode.success and info["tick"] == episode.ticks
    worlds = episode.worlds()
    assert collisions == [w.collisions for w in worlds[1:]]
    assert info["collisions"] == episode.collisions
    assert info["waypoint_index"] == episode.waypoints_reached


def test_the_environment_replays_rollout_policy_world_by_world():
    """Unwrapped on the same Scenario object, the env's worlds are the episode's worlds."""
    scenario = load_scenario("simple-dynamic")
    policy = Demonstrator(style="smooth")
    env = LearchNavEnv(scenario)
    env.reset(options={"start": scenario.starts[1]})
    worlds = [env.world]
    while not (worlds[-1].done or worlds[-1].timed_out):
        env.step(env.policy_action(policy))
        worlds.append(env.world)
    assert worlds == rollout_policy(policy, scenario, start=scenario.starts[1]).worlds()


# --------------------------------------------------------------------------------------------
# The documentation's examples


def _python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


@pytest.mark.parametrize("index", [0, 1, 2])
def test_the_docs_loops_run(index, capsys):
    blocks = _python_blocks(ROOT / "docs" / "gym.md")
    assert len(blocks) == 3
    exec(compile(textwrap.dedent(blocks[index]), f"docs/gym.md[{index}]", "exec"), {})
    printed = capsys.readouterr().out.split()
    if index == 1:
        assert printed[0] == "True"  # the model finishes complex
    elif index == 2:
        assert printed[:5] == ["(1024,", "3,", "5,", "5)", "float64"]  # windows, rewards
    else:
        assert printed[-1] == "3)"  # an RGB frame
