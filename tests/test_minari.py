"""Minari datasets (docs/minari.md): export and import round trips, minari's own loading API,
and bad datasets refused in one line.

These tests need the extra ``learch-nav[minari]``. Without it they are skipped (never passed):
``scripts/test_minari.sh`` runs them in an environment of their own, with
``LEARCH_NAV_MINARI=required``, under which a missing minari fails them instead.
"""

from __future__ import annotations

import json
import os
import random
from pathlib import Path

import numpy as np
import pytest

if os.environ.get("LEARCH_NAV_MINARI") == "required":
    import h5py
    import minari
else:
    minari = pytest.importorskip(
        "minari", reason="the minari extra is not installed: scripts/test_minari.sh runs these tests")
    h5py = pytest.importorskip(
        "h5py", reason="the minari extra is not installed: scripts/test_minari.sh runs these tests")

import gymnasium  # noqa: E402

import learch.gym  # noqa: E402,F401 - registers the environments
from learch.cli import main  # noqa: E402
from learch.core.scenario import bundled_names, load_scenario  # noqa: E402
from learch.core.world import initial_world, step, valid_commands  # noqa: E402
from learch.demos.files import (  # noqa: E402
    Demonstration, demonstration_to_dict, load_folder, save_demonstration,
)
from learch.expert.demonstrator import Demonstrator  # noqa: E402
from learch.gym import minari as datasets  # noqa: E402

pytestmark = pytest.mark.minari

CREATED = "2026-12-23T20:00:00+00:00"


def _walk(scenario, seed: int, limit: int | None = None) -> tuple[str, ...]:
    """A seeded random walk of valid commands until the episode is over (or ``limit``)."""
    rng = random.Random(seed)
    world = initial_world(scenario, scenario.starts[seed % len(scenario.starts)])
    commands = []
    while not world.over and (limit is None or len(commands) < limit):
        command = rng.choice(valid_commands(world))
        commands.append(command)
        world = step(world, command)
    return tuple(commands)


def _demos_of(name: str) -> list[Demonstration]:
    """Four demonstrations of every kind of record: the scripted demonstrator's (a seed, no
    label), a correction (take-over, hand-back, reason, label), a person's walk without a
    seed (to the horizon: outcome failure, or success), and one stopped early (unfinished)."""
    scenario = load_scenario(name)
    expert = Demonstrator("smooth").demonstrate(scenario, seed=3, created=CREATED)
    n = len(expert.commands)
    walk = _walk(scenario, seed=5)
    start = scenario.starts[5 % len(scenario.starts)]
    return [
        expert,
        Demonstration(scenario, expert.start, expert.commands, source="correction", seed=None,
                      created="2026-12-23T20:00:01+00:00", instances_from=n // 3,
                      handback=(2 * n) // 3, takeover_reason="asked:uncertain", label="review"),
        Demonstration(scenario, start, walk, source="human", created="2026-12-23T20:00:02+00:00",
                      label="bad"),
        Demonstration(scenario, expert.start, expert.commands[: max(1, n // 2)], source="human",
                      created="2026-12-23T20:00:03+00:00", label="good"),
    ]


@pytest.fixture
def datasets_root(tmp_path, monkeypatch) -> Path:
    """Minari's local datasets in a temporary folder (``MINARI_DATASETS_PATH``)."""
    root = tmp_path / "minari-datasets"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def _run(capsys, *argv) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("name", bundled_names())
def test_every_bundled_scenario_round_trips_exactly(name, tmp_path, capsys):
    folder = tmp_path / "demos"
    originals = _demos_of(name)
    for demo in originals:
        save_demonstration(demo, folder)
    status, out, err = _run(capsys, "export", "--demos", str(folder), "--format", "minari",
                            "--dataset-id", f"learch-nav/{name}/mixed-v0",
                            "--out", str(tmp_path / "dataset"))
    assert (status, err) == (0, ""), err
    assert f"exported 4 demonstrations of {name!r}" in out
    status, out, err = _run(capsys, "import", "--dataset", str(tmp_path / "dataset"),
                            "--out", str(tmp_path / "back"))
    assert (status, err) == (0, ""), err
    assert "4 written, 0 already there" in out
    back, warnings = load_folder(tmp_path / "back")
    assert warnings == []
    by_created = {demo.created: demo for demo in back}
    for demo in originals:
        again = by_created[demo.created]
        assert again == demo  # commands, start, scenario and its hash, source, seed, label, ...
        assert again.commands == demo.commands and again.start == demo.start
        assert again.scenario.content_hash == demo.scenario.content_hash
    # The files themselves come back byte for byte, under the same names.
    for path in sorted(folder.iterdir()):
        assert (tmp_path / "back" / path.name).read_bytes() == path.read_bytes()
    # Importing again writes nothing.
    status, out, _ = _run(capsys, "import", "--dataset", str(tmp_path / "dataset"),
                          "--out", str(tmp_path / "back"))
    assert status == 0 and "0 written, 4 already there" in out
    assert len(list((tmp_path / "back").iterdir())) == 4


def test_minari_load_dataset_iterates_the_episodes_of_the_environment(datasets_root, tmp_path,
                                                                      capsys):
    originals = _demos_of("complex")
    for demo in originals:
        save_demonstration(demo, tmp_path / "demos")
    dataset_id = "learch-nav/complex/teacher-v0"
    status, out, err = _run(capsys, "export", "--demos", str(tmp_path / "demos"),
                            "--format", "minari", "--dataset-id", dataset_id)
    assert (status, err) == (0, ""), err
    assert str(datasets_root / "learch-nav" / "complex" / "teacher-v0") in out
    assert dataset_id in minari.list_local_datasets()

    dataset = minari.load_dataset(dataset_id)
    assert dataset.spec.dataset_id == dataset_id
    assert dataset.env_spec.id == "learch-nav/complex-v0"
    assert dataset.total_episodes == 4
    assert dataset.total_steps == sum(len(demo) for demo in originals)
    env = gymnasium.make("learch-nav/complex-v0")
    assert dataset.observation_space == env.observation_space
    assert dataset.action_space == env.action_space
    assert dataset.recover_environment().spec.id == "learch-nav/complex-v0"
    by_created = {demo.created: demo for demo in originals}
    metadatas = list(dataset.storage.get_episode_metadata(dataset.episode_indices))
    episodes = list(dataset.iterate_episodes())
    assert len(episodes) == 4
    assert sorted(m["learch_nav"]["created"] for m in metadatas) == sorted(by_created)
    for episode, metadata in zip(episodes, metadatas):
        _check_episode(env, episode, metadata, by_created[metadata["learch_nav"]["created"]])


def _check_episode(env, episode, metadata, demo) -> None:
    """The episode is the environment's, played from the demonstration's start; its metadata
    hold the demonstration's record."""
    commands = env.unwrapped.commands
    assert episode.actions.tolist() == [commands.index(c) for c in demo.commands]
    assert len(episode) == len(demo.commands)
    observation, _ = env.reset(options={"start": demo.start})
    expected = [observation]
    rewards, terminated, truncated = [], [], []
    for action in episode.actions:
        observation, reward, term, trunc, _ = env.step(int(action))
        expected.append(observation)
        rewards.append(reward)
        terminated.append(term)
        truncated.append(trunc)
    for key in ("window", "goal", "approach"):
        assert episode.observations[key].shape[0] == len(demo.commands) + 1
        assert np.array_equal(episode.observations[key], np.stack([o[key] for o in expected]))
    assert np.allclose(episode.rewards, rewards)
    assert episode.terminations.tolist() == terminated
    assert episode.truncations.tolist() == truncated
    assert episode.infos["robot"].tolist()[0] == list(demo.start)
    assert episode.infos["action_mask"].shape == (len(demo.commands) + 1, len(commands))
    outcome = demonstration_to_dict(demo)["outcome"]
    assert bool(episode.terminations[-1]) == (outcome == "success")
    assert bool(episode.truncations[-1]) == (outcome == "failure")
    record = metadata["learch_nav"]
    assert record["scenario_hash"] == demo.scenario.content_hash
    assert record["commands"] == "".join(c[0].upper() for c in demo.commands)
    assert record["start"].tolist() == list(demo.start)
    assert record["source"] == demo.source
    assert record.get("label") == demo.label
    assert metadata["options"]["start"].tolist() == list(demo.start)
    assert metadata.get("seed") == demo.seed


def test_a_dataset_id_is_found_among_the_local_datasets(datasets_root, tmp_path, capsys):
    save_demonstration(_demos_of("trap")[0], tmp_path / "demos")
    dataset_id = "learch-nav/trap/one-v0"
    assert _run(capsys, "export", "--demos", str(tmp_path / "demos"), "--format", "minari",
                "--dataset-id", dataset_id)[0] == 0
    status, out, err = _run(capsys, "import", "--dataset", dataset_id, "--out",
                            str(tmp_path / "back"))
    assert (status, err) == (0, ""), err
    assert [p.name for p in (tmp_path / "back").iterdir()] == \
        [p.name for p in (tmp_path / "demos").iterdir()]
    # The data folder itself is a dataset's path too.
    status, _, err = _run(capsys, "import", "--dataset",
                          str(datasets_root / dataset_id / "data"), "--out", str(tmp_path / "b2"))
    assert (status, err) == (0, ""), err


def test_export_takes_the_scenario_of_the_id_and_says_what_it_left_out(tmp_path, capsys):
    folder = tmp_path / "demos"
    save_demonstration(_demos_of("trap")[0], folder)
    save_demonstration(_demos_of("smooth-turn")[0], folder)
    (folder / "broken.yaml").write_text("format: x\n")
    trap = load_scenario("trap")
    save_demonstration(Demonstration(trap, trap.starts[0], (), created=CREATED), folder)
    status, out, err = _run(capsys, "export", "--demos", str(folder), "--format", "minari",
                            "--dataset-id", "learch-nav/trap/t-v0", "--out", str(tmp_path / "d"))
    assert status == 0
    assert "exported 1 demonstrations of 'trap'" in out and "left out 1 of other scenarios" in out
    lines = err.splitlines()
    assert len(lines) == 2 and "skipped" in lines[0] and "broken.yaml" in lines[0]
    assert "with no commands" in lines[1] and CREATED in lines[1]
    assert minari.MinariDataset(tmp_path / "d" / "data").total_episodes == 1


def _one_line_exit_2(capsys, *argv) -> str:
    status, out, err = _run(capsys, *argv)
    assert status == 2, (out, err)
    assert err.startswith("learch-nav: error: ") and err.count("\n") == 1, err
    return err


def test_export_refuses_an_existing_dataset_and_a_folder_without_the_scenario(tmp_path, capsys):
    folder = tmp_path / "demos"
    save_demonstration(_demos_of("trap")[0], folder)
    args = ["export", "--demos", str(folder), "--format", "minari",
            "--dataset-id", "learch-nav/trap/t-v0", "--out", str(tmp_path / "d")]
    assert _run(capsys, *args)[0] == 0
    before = sorted(p.relative_to(tmp_path) for p in (tmp_path / "d").rglob("*"))
    err = _one_line_exit_2(capsys, *args)
    assert "already exists" in err
    assert sorted(p.relative_to(tmp_path) for p in (tmp_path / "d").rglob("*")) == before
    err = _one_line_exit_2(capsys, "export", "--demos", str(folder), "--format", "minari",
                           "--dataset-id", "learch-nav/complex/t-v0", "--out", str(tmp_path / "e"))
    assert "no demonstration of 'complex'" in err and not (tmp_path / "e").exists()
    err = _one_line_exit_2(capsys, "export", "--demos", str(tmp_path / "nothing"), "--format",
                           "minari", "--dataset-id", "learch-nav/trap/t-v0")
    assert "no such folder" in err
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.fixture
def exported(tmp_path, capsys) -> Path:
    """A dataset of two trap demonstrations, at ``tmp_path / "d"``."""
    for demo in _demos_of("trap")[:2]:
        save_demonstration(demo, tmp_path / "demos")
    assert _run(capsys, "export", "--demos", str(tmp_path / "demos"), "--format", "minari",
                "--dataset-id", "learch-nav/trap/t-v0", "--out", str(tmp_path / "d"))[0] == 0
    return tmp_path / "d"


def _import_refused(capsys, dataset, out: Path) -> str:
    err = _one_line_exit_2(capsys, "import", "--dataset", str(dataset), "--out", str(out))
    assert not out.exists(), "a refused dataset wrote files"
    return err


def test_a_dataset_of_another_environment_is_refused(tmp_path, capsys, monkeypatch):
    env = gymnasium.make("CartPole-v1")
    observation, _ = env.reset(seed=0)
    observations, actions = [observation], []
    for _ in range(5):
        observation, *_ = env.step(0)
        observations.append(observation)
        actions.append(0)
    buffer = minari.data_collector.EpisodeBuffer(
        observations=np.stack(observations), actions=np.asarray(actions),
        rewards=[1.0] * 5, terminations=[False] * 5, truncations=[False] * 5)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "root"))
    minari.create_dataset_from_buffers("cartpole/test-v0", [buffer], env=env, eval_env=env,
                                       algorithm_name="none", author="test",
                                       author_email="t@example.org", code_permalink="x",
                                       description="a dataset of another environment")
    err = _import_refused(capsys, tmp_path / "root" / "cartpole" / "test-v0", tmp_path / "back")
    assert "env_spec: 'CartPole-v1' is not a learch-nav environment" in err


@pytest.mark.parametrize("other, message", [
    ("complex", "episode 0: scenario: 'trap', not the dataset environment's (learch-nav/complex-v0)"),
    ("simple-dynamic", "observation_space: not learch-nav/simple-dynamic-v0's"),
])
def test_a_dataset_claiming_another_learch_nav_environment_is_refused(other, message, exported,
                                                                     tmp_path, capsys):
    path = exported / "data" / "metadata.json"
    metadata = json.loads(path.read_text())
    metadata["env_spec"] = metadata["env_spec"].replace("trap", other)
    path.write_text(json.dumps(metadata))
    err = _import_refused(capsys, exported, tmp_path / "back")
    assert message in err


def test_missing_and_unreadable_datasets_are_refused(tmp_path, datasets_root, capsys):
    err = _import_refused(capsys, tmp_path / "no-such-folder", tmp_path / "back")
    assert "no such folder or Minari dataset id" in err
    err = _import_refused(capsys, "learch-nav/trap/nothing-v0", tmp_path / "back")
    assert "no such dataset among the local Minari datasets" in err
    (tmp_path / "empty").mkdir()
    err = _import_refused(capsys, tmp_path / "empty", tmp_path / "back")
    assert "not a Minari dataset (no data/metadata.json" in err
    (tmp_path / "file.hdf5").write_bytes(b"not hdf5")
    err = _import_refused(capsys, tmp_path / "file.hdf5", tmp_path / "back")
    assert "a file, not a dataset's folder" in err
    (tmp_path / "bad" / "data").mkdir(parents=True)
    (tmp_path / "bad" / "data" / "metadata.json").write_text("{}")
    err = _import_refused(capsys, tmp_path / "bad", tmp_path / "back")
    assert "not a readable Minari dataset" in err


def test_a_missing_or_broken_data_file_is_refused(exported, tmp_path, capsys):
    data = exported / "data" / "main_data.hdf5"
    content = data.read_bytes()
    data.write_bytes(content[: len(content) // 2])
    err = _import_refused(capsys, exported, tmp_path / "back")
    assert "the episodes cannot be read" in err
    data.write_bytes(b"not an HDF5 file")
    err = _import_refused(capsys, exported, tmp_path / "back")
    assert "the episodes cannot be read" in err
    data.unlink()
    err = _import_refused(capsys, exported, tmp_path / "back")
    assert "not a readable Minari dataset" in err and "No data found" in err


def test_a_dataset_whose_actions_differ_from_the_record_is_refused(exported, tmp_path, capsys):
    with h5py.File(exported / "data" / "main_data.hdf5", "a") as file:
        actions = file["episode_1/actions"]
        actions[2] = 1 if actions[2] == 0 else 0
    err = _import_refused(capsys, exported, tmp_path / "back")
    assert "episode 1: actions: action" in err and "at step 2" in err


def test_an_edited_record_gets_every_file_check(exported, tmp_path, capsys):
    with h5py.File(exported / "data" / "main_data.hdf5", "a") as file:
        attrs = file["episode_0"].attrs
        attrs["learch_nav/scenario_hash"] = "0" * 64
    err = _import_refused(capsys, exported, tmp_path / "back")
    assert "episode 0: scenario_hash:" in err and "changed" in err


def test_a_missing_record_field_is_named(exported, tmp_path, capsys):
    with h5py.File(exported / "data" / "main_data.hdf5", "a") as file:
        del file["episode_1"].attrs["learch_nav/source"]
    err = _import_refused(capsys, exported, tmp_path / "back")
    assert "episode 1: source: missing" in err


def test_episodes_without_the_record_are_refused(exported, tmp_path, capsys):
    with h5py.File(exported / "data" / "main_data.hdf5", "a") as file:
        attrs = file["episode_0"].attrs
        for key in [key for key in attrs if key.startswith("learch_nav/")]:
            del attrs[key]
    err = _import_refused(capsys, exported, tmp_path / "back")
    assert "episode 0: no learch-nav record in the episode's metadata" in err


def test_a_seed_beyond_64_bits_is_refused_before_anything_is_written(tmp_path):
    demo = _demos_of("trap")[0]
    huge = Demonstration(demo.scenario, demo.start, demo.commands, source=demo.source,
                         seed=2**70, created=CREATED)
    with pytest.raises(datasets.DatasetError, match=r"seed: .* does not fit in 64 bits"):
        datasets.export_dataset([huge], "learch-nav/trap/t-v0", tmp_path / "d")
    assert list(tmp_path.iterdir()) == []


def test_the_record_metadata_name_the_null_fields():
    demo = _demos_of("trap")[2]
    metadata = datasets.record_metadata(demo)
    assert metadata["learch_nav/null_fields"].split() == [
        "scenario_path", "seed", "handback", "takeover_reason"]
    assert metadata["learch_nav/label"] == "bad"
    assert metadata["learch_nav/final/robot"] == list(demo.worlds()[-1].robot)
    doc = datasets.record_document(
        {"learch_nav": {key.split("/", 1)[1]: value for key, value in metadata.items()
                        if key.count("/") == 1}
         | {"final": demonstration_to_dict(demo)["final"]}}, "here")
    assert doc == demonstration_to_dict(demo)
    assert list(doc) == list(demonstration_to_dict(demo))
