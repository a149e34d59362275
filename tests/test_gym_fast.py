"""The fast Gymnasium paths (learch.gym.tables, learch.gym.vector; docs/gym.md, "Speed"): the
tabulated single environment steps as learch.core.world.step does, and the batched environment
returns bit for bit what make_vec(..., "sync") returns."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import learch.gym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import SyncVectorEnv  # noqa: E402
from learch.core.scenario import bundled_names, load_scenario, parse_scenario  # noqa: E402
from learch.core.world import InvalidCommand, agents_depend_on_robot, step  # noqa: E402
from learch.gym import LearchNavEnv, env_id  # noqa: E402
from learch.gym import tables as gym_tables  # noqa: E402
from learch.gym.vector import LearchNavVectorEnv, make_vector_env  # noqa: E402

# An agent walks into the robot's path from the right (a swap on the first tick), another
# stands in the way, an `ahead` agent that does not yield respawns across the top edge and waits
# for a scripted agent that crosses its column (and may step onto it: two agents on one cell).
CROSSING = """
name: crossing
map: |
  ......
  ......
  ......
starts: [[0, 0], [0, 2], [5, 2]]
waypoints: [[5, 0], [0, 2]]
horizon: 60
agents:
  - {name: walker, start: [1, 0], motion: {type: script, moves: LR, loop: true}}
  - {name: post, start: [3, 1], motion: {type: script, moves: ""}}
  - {name: riser, start: [4, 0], motion: {type: ahead, direction: up, period: 2, respawn: true}}
  - {name: crosser, start: [3, 2], motion: {type: script, moves: RL, loop: true}}
"""


def crossing():
    return parse_scenario(CROSSING, source="crossing.yaml")


def policy_actions(rng: np.random.Generator, masks: np.ndarray) -> np.ndarray:
    """Masked random actions, and every seventh row a uniformly random (maybe invalid) one."""
    masks = np.atleast_2d(masks)
    picks = (rng.random(len(masks)) * masks.sum(axis=1)).astype(np.int64)
    actions = (masks.cumsum(axis=1) > picks[:, None]).argmax(axis=1)
    wild = rng.random(len(masks)) < 1 / 7
    return np.where(wild, rng.integers(0, masks.shape[1], len(masks)), actions)


def assert_identical(a, b, where: str = "") -> None:
    """Equal keys, types, dtypes, shapes and bytes (object arrays: equal Python values)."""
    if isinstance(a, (tuple, list)):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_identical(x, y, f"{where}[{i}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), (where, sorted(a), sorted(b))
        for key in a:
            assert_identical(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), where
        assert (a.dtype, a.shape) == (b.dtype, b.shape), (where, a.dtype, b.dtype, a.shape, b.shape)
        if a.dtype == object:
            assert [type(v) for v in a.tolist()] == [type(v) for v in b.tolist()], where
            assert a.tolist() == b.tolist(), where
        else:
            assert a.tobytes() == b.tobytes(), (where, a, b)
    else:
        assert type(a) is type(b) and a == b, (where, a, b)


# --------------------------------------------------------------------------------------------
# The single environment: tables against the world model


def compare_single(scenario, steps: int, seed: int) -> dict:
    """Step the tabulated env and the reference env (world.step every tick) alike; every
    transition and every world identical. Returns what happened, to check it was not idle."""
    fast, reference = LearchNavEnv(scenario), LearchNavEnv(scenario, precompute=False)
    assert reference.timeline is None
    rng = np.random.default_rng(seed)
    seen = {"collisions": 0, "invalid": 0, "episodes": 0, "waypoints": 0}
    out_fast, out_ref = fast.reset(seed=seed), reference.reset(seed=seed)
    for tick in range(steps):
        assert_identical(out_fast, out_ref, f"tick {tick}")
        assert fast.world == reference.world
        assert fast.world.last_command == reference.world.last_command
        info = out_fast[-1]
        if len(out_fast) == 5 and (out_fast[2] or out_fast[3]):
            seen["episodes"] += 1
            out_fast, out_ref = fast.reset(), reference.reset()
            continue
        action = int(policy_actions(rng, info["action_mask"])[0])
        out_fast, out_ref = fast.step(action), reference.step(action)
        seen["collisions"] += len(fast.world.collided)
        seen["invalid"] += out_fast[-1]["invalid_action"]
        seen["waypoints"] += out_fast[-1]["waypoint_index"] > info["waypoint_index"]
    return seen


@pytest.mark.parametrize("name", bundled_names())
def test_the_tables_step_as_the_world_model_does(name):
    scenario = load_scenario(name)
    seen = compare_single(scenario, steps=1_500, seed=11)
    assert seen["episodes"] > 0 and seen["invalid"] > 0
    # Yielding agents depend on the robot: such a world is never tabulated.
    assert (LearchNavEnv(scenario).timeline is None) == agents_depend_on_robot(scenario)


def test_swaps_respawns_and_shared_cells_step_as_the_world_model_does():
    seen = compare_single(crossing(), steps=3_000, seed=3)
    assert seen["collisions"] > 0 and seen["waypoints"] > 0 and seen["episodes"] > 0


def test_a_swap_is_a_collision_in_the_tables():
    env = LearchNavEnv(crossing())
    env.reset(options={"start": (0, 0)})
    obs, reward, *_ = env.step(env.command_index("right"))  # the walker comes left: they swap
    assert env.world.collided == (0,) and env.world.robot == (1, 0)
    before = LearchNavEnv(crossing(), precompute=False)
    before.reset(options={"start": (0, 0)})
    assert step(before.world, "right").collided == (0,)
    assert reward == pytest.approx(-1.01)


def test_the_window_agrees_where_the_window_table_is_not_kept(monkeypatch):
    monkeypatch.setattr(gym_tables, "WINDOWS_BYTES", 0)
    monkeypatch.setattr(gym_tables, "_TABLES", {})
    assert LearchNavEnv(crossing()).timeline.windows is None
    seen = compare_single(crossing(), steps=500, seed=5)
    assert seen["episodes"] > 0


def test_a_world_too_large_to_tabulate_takes_the_reference_path(monkeypatch):
    monkeypatch.setattr(gym_tables, "TIMELINE_BYTES", 0)
    monkeypatch.setattr(gym_tables, "_TABLES", {})
    assert LearchNavEnv(crossing()).timeline is None
    assert isinstance(make_vector_env(2, crossing()), SyncVectorEnv)


def test_environments_of_one_scenario_share_read_only_tables():
    first, second = gymnasium.make(env_id("complex")), gymnasium.make(env_id("complex"))
    assert first.unwrapped.scenario is not second.unwrapped.scenario
    assert first.unwrapped.cells is second.unwrapped.cells
    assert first.unwrapped.timeline is second.unwrapped.timeline
    with pytest.raises(ValueError, match="read-only"):
        first.unwrapped.timeline.hits[0, 0, 0] = 1
    obs, _ = first.reset(seed=0)
    obs["window"][:] = 9  # observations are fresh copies: the tables stay as they were
    assert_identical(first.reset(seed=0)[0], second.reset(seed=0)[0])


def test_check_env_passes_on_the_reference_path():
    env = gymnasium.make(env_id("complex"), precompute=False)
    assert env.unwrapped.timeline is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


# --------------------------------------------------------------------------------------------
# The batched environment against make_vec(..., "sync")


def compare_batched(name_or_scenario, copies: int, steps: int, seed: int,
                    **kwargs) -> tuple[object, int]:
    """Step make_vec's vector entry point and its sync mode alike; every result identical.
    Returns the batched env and the number of episodes that ended."""
    if isinstance(name_or_scenario, str):
        made = [gymnasium.make_vec(env_id(name_or_scenario), num_envs=copies,
                                   vectorization_mode=mode, **kwargs)
                for mode in ("vector_entry_point", "sync")]
    else:
        made = [make_vector_env(copies, name_or_scenario, **kwargs),
                SyncVectorEnv([lambda: LearchNavEnv(name_or_scenario, **kwargs)] * copies)]
    batched, sync = made
    rng = np.random.default_rng(seed)
    out_b, out_s = batched.reset(seed=seed), sync.reset(seed=seed)
    ended = 0
    for tick in range(steps):
        assert_identical(out_b, out_s, f"step {tick}")
        actions = policy_actions(rng, out_s[-1]["action_mask"])
        out_b, out_s = batched.step(actions), sync.step(actions)
        ended += int(np.sum(out_s[2] | out_s[3]))
    assert_identical(out_b, out_s, "last step")
    return batched, ended


@pytest.mark.parametrize("name", bundled_names())
def test_the_batched_env_returns_what_sync_returns(name):
    """10,000 transitions (8 copies, 1,250 steps) of every bundled scenario, bit for bit."""
    batched, ended = compare_batched(name, copies=8, steps=1_250, seed=21)
    assert ended > 0
    tabulated = not agents_depend_on_robot(load_scenario(name))
    assert isinstance(batched.unwrapped, LearchNavVectorEnv) == tabulated


def test_the_batched_env_gathers_windows_without_the_table(monkeypatch):
    monkeypatch.setattr(gym_tables, "WINDOWS_BYTES", 0)
    monkeypatch.setattr(gym_tables, "_TABLES", {})
    batched, ended = compare_batched(crossing(), copies=4, steps=300, seed=2)
    assert batched.timeline.windows is None and ended > 0


def test_the_batched_env_with_a_time_limit_and_other_rewards():
    rewards = learch.gym.Rewards(waypoint=3.0, collision=-0.7, tick=-0.3, invalid=-0.05)
    batched, ended = compare_batched("complex", copies=5, steps=200, seed=4,
                                     max_episode_steps=17, rewards=rewards)
    assert ended >= 5 * 11  # every copy truncated every 17 steps


def test_the_batched_env_resets_at_a_given_start_and_with_seed_lists():
    batched = make_vector_env(3, "complex")
    sync = gymnasium.make_vec(env_id("complex"), num_envs=3, vectorization_mode="sync")
    assert_identical(batched.reset(seed=[1, 2, 3]), sync.reset(seed=[1, 2, 3]))
    obs, info = batched.reset(seed=[5, None, 7], options={"start": (3, 5)})
    assert info["robot"].tolist() == [(3, 5)] * 3
    assert_identical((obs, info), sync.reset(seed=[5, None, 7], options={"start": (3, 5)}))


def test_the_batched_env_resets_some_copies_as_sync_does():
    batched = make_vector_env(4, "complex")
    sync = gymnasium.make_vec(env_id("complex"), num_envs=4, vectorization_mode="sync")
    out = sync.reset(seed=8)
    assert_identical(batched.reset(seed=8), out)
    rng = np.random.default_rng(8)
    mask = np.array([True, False, True, False])
    for round_ in range(3):
        for _ in range(30):
            actions = policy_actions(rng, out[-1]["action_mask"])
            out = sync.step(actions)
            assert_identical(batched.step(actions), out)
        seeds = [round_, None, 10 + round_, None]
        out = sync.reset(seed=seeds, options={"reset_mask": mask.copy()})
        assert_identical(batched.reset(seed=seeds, options={"reset_mask": mask.copy()}), out)
        assert out[1]["_robot"].tolist() == mask.tolist()
        mask = ~mask
    with pytest.raises(ValueError, match="at least one True value"):
        batched.reset(options={"reset_mask": np.zeros(4, dtype=bool)})


def test_the_batched_env_refuses_bad_input():
    batched = make_vector_env(2, "complex", invalid_action="raise")
    with pytest.raises(gymnasium.error.ResetNeeded):
        batched.step(np.zeros(2, dtype=np.int64))
    obs, info = batched.reset(seed=0, options={"start": (1, 1)})
    down = batched.commands.index("down")
    with pytest.raises(InvalidCommand, match=r"copy 0: action 4 \('down'\) is not valid at tick 0"):
        batched.step(np.array([down, down]))
    with pytest.raises(ValueError, match="are not in MultiDiscrete"):
        batched.step(np.array([0, 5]))
    with pytest.raises(ValueError, match="unknown reset option 'begin'"):
        batched.reset(options={"begin": (0, 0)})
    with pytest.raises(ValueError, match="does not render"):
        make_vector_env(2, "complex", render_mode="rgb_array")


def test_make_vec_defaults_to_the_batched_env():
    env = gymnasium.make_vec(env_id("complex"), num_envs=4)
    assert isinstance(env.unwrapped, LearchNavVectorEnv)
    assert env.single_action_space == gymnasium.spaces.Discrete(5)
    assert env.observation_space["window"].shape == (4, 3, 5, 5)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    yielding = gymnasium.make_vec(env_id("gateway-yield"), num_envs=2)
    assert isinstance(yielding.unwrapped, SyncVectorEnv)
