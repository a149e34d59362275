"""Demonstrations as Minari datasets, and back (docs/design.md §4; docs/minari.md).

A Minari dataset (Farama's format for offline RL and imitation data, built on Gymnasium) holds
episodes of one environment: here ``learch-nav/<scenario>-v0``, one bundled scenario, its
environment spec recorded so ``dataset.recover_environment()`` rebuilds it. Each demonstration
is one episode:

* ``observations``, ``actions``, ``rewards``, ``terminations``, ``truncations`` are what
  :class:`~learch.gym.env.LearchNavEnv` gives when its commands are played from
  ``reset(seed=demo.seed, options={"start": demo.start})`` (observations and infos: one more
  than actions, the reset's first); ``infos`` keep ``action_mask``, ``tick``, ``robot``,
  ``waypoint_index`` and ``collisions``.
* The episode's metadata (``seed``, ``options/start`` as Minari writes them) carry the
  demonstration's own record under ``learch_nav/``: every field of its file
  (docs/demonstrations.md), each as it is in the file (``final`` as ``learch_nav/final/robot``
  and so on). HDF5 attributes cannot be null: the fields that are ``null`` are named, space
  separated, in ``learch_nav/null_fields``.

Reading a dataset back rebuilds each file's mapping from that record and loads it with every
check a file gets (:func:`learch.demos.checks.demonstration_from_dict`: scenario hash, replay,
final state), then checks that the episode's actions are the record's commands. A dataset of
another environment, one without the record, a missing path: one line, :class:`DatasetError`.

The ``minari`` package (the optional extra ``learch-nav[minari]``: ``minari[hdf5]``) is imported
only when a dataset is read or written. Episodes are handed to Minari whole (an
``EpisodeBuffer`` of arrays), so writing needs neither ``minari[create]`` nor jax, which only
Minari's step-by-step ``DataCollector`` uses.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from learch.core.errors import UserError, short
from learch.core.scenario import bundled_names
from learch.demos.checks import FIELDS, FORMAT, VERSION, demonstration_from_dict
from learch.demos.files import demonstration_to_dict
from learch.demos.record import Demonstration
from learch.gym.registration import NAMESPACE, env_id

EXTRA = "pip install 'learch-nav[minari]'"
"""How to get the optional extra that reads and writes Minari datasets."""
RECORD = "learch_nav"
"""The group of a demonstration's record in an episode's metadata."""
NULL_FIELDS = "null_fields"
"""The record's entry naming, space separated, the fields that are ``null`` in the file."""
INFO_KEYS = ("action_mask", "tick", "robot", "waypoint_index", "collisions")
"""The environment's info entries kept for every step (and the reset)."""
DATASET_ID = re.compile(
    rf"{re.escape(NAMESPACE)}/(?P<scenario>[-_A-Za-z0-9]+)/(?P<name>[-_A-Za-z0-9]+?)-v(?P<version>\d+)"
)
"""``learch-nav/<scenario>/<name>-v<version>``: the dataset ids this project writes."""
_MINARI_ID = re.compile(r"(?:[-_\w][-_\w/]*[-_\w]+/)?[-_\w]+?-v\d+")
_ENV_ID = re.compile(rf"{re.escape(NAMESPACE)}/(?P<scenario>[-_A-Za-z0-9]+)-v0")
_INT64 = (-(2**63), 2**63 - 1)


class DatasetError(UserError):
    """A Minari dataset that cannot be written or read; one line naming it and the field."""


def minari_module():
    """The ``minari`` package, with HDF5 storage; :class:`DatasetError` naming the extra when
    it is not installed."""
    try:
        import minari
        import h5py  # noqa: F401 - Minari's HDF5 storage needs it; say so before it is used
    except ImportError as error:
        raise DatasetError(
            f"Minari datasets need the minari extra, not installed here ({EXTRA}): {error}"
        ) from None
    return minari


# -------------------------------------------------------------------------------------------
# Dataset ids and where datasets live


def parse_dataset_id(dataset_id: str) -> tuple[str, str, int]:
    """``(scenario, name, version)`` of ``learch-nav/<scenario>/<name>-v<version>``, the
    scenario a bundled one; :class:`DatasetError` otherwise."""
    match = DATASET_ID.fullmatch(dataset_id)
    if match is None:
        raise DatasetError(
            f"--dataset-id: {short(dataset_id)} is not of the form "
            f"{NAMESPACE}/<scenario>/<name>-v<version> (for example {NAMESPACE}/complex/expert-v0)"
        )
    scenario = match["scenario"]
    if scenario not in bundled_names():
        raise DatasetError(
            f"--dataset-id: {short(dataset_id)}: {scenario!r} is not a bundled scenario "
            f"(bundled: {', '.join(bundled_names())})"
        )
    return scenario, match["name"], int(match["version"])


def default_path(dataset_id: str) -> Path:
    """Where Minari keeps the dataset ``dataset_id`` (``$MINARI_DATASETS_PATH`` or
    ``~/.minari/datasets``, then the id): what ``minari.load_dataset`` reads."""
    from minari.storage.datasets_root_dir import get_dataset_path

    return Path(get_dataset_path(dataset_id))


# -------------------------------------------------------------------------------------------
# Writing


def episode_arrays(demo: Demonstration, env: gymnasium.Env) -> dict[str, Any]:
    """The episode of ``demo`` in ``env`` (its commands played from its start): the arrays of a
    Minari ``EpisodeBuffer``. ``env`` must be the environment of ``demo``'s scenario."""
    unwrapped = env.unwrapped
    observation, info = env.reset(seed=demo.seed, options={"start": tuple(demo.start)})
    observations, infos = [observation], [info]
    actions, rewards, terminations, truncations = [], [], [], []
    for tick, command in enumerate(demo.commands):
        action = unwrapped.command_index(command)
        observation, reward, terminated, truncated, info = env.step(action)
        if info["invalid_action"]:  # pragma: no cover - a loaded demonstration replays
            raise DatasetError(f"tick {tick}: command {command!r} is not valid in the environment")
        observations.append(observation)
        infos.append(info)
        actions.append(action)
        rewards.append(float(reward))
        terminations.append(bool(terminated))
        truncations.append(bool(truncated))
    return {
        "observations": {key: np.stack([o[key] for o in observations]) for key in observations[0]},
        "actions": np.asarray(actions, dtype=np.int64),
        "rewards": rewards,
        "terminations": terminations,
        "truncations": truncations,
        "infos": {key: np.asarray([i[key] for i in infos]) for key in INFO_KEYS},
    }


def record_metadata(demo: Demonstration, where: str = "<demonstration>") -> dict[str, Any]:
    """The episode metadata that carry ``demo``'s record (the module docstring): its file's
    fields under ``learch_nav/``, the null ones named in ``learch_nav/null_fields``."""
    metadata: dict[str, Any] = {}
    nulls = []
    for field, value in demonstration_to_dict(demo).items():
        if value is None:
            nulls.append(field)
            continue
        entries = value.items() if isinstance(value, dict) else [(None, value)]
        for part, item in entries:
            key = f"{RECORD}/{field}" if part is None else f"{RECORD}/{field}/{part}"
            for number in item if isinstance(item, list) else [item]:
                if type(number) is int and not _INT64[0] <= number <= _INT64[1]:
                    raise DatasetError(f"{where}: {field}: {short(number)} does not fit in "
                                       "64 bits, which a Minari (HDF5) dataset stores")
            metadata[key] = item
    metadata[f"{RECORD}/{NULL_FIELDS}"] = " ".join(nulls)
    return metadata


def _dataset_metadata(dataset_id: str, demos: list[Demonstration], exporter: str) -> dict[str, Any]:
    import minari

    sources = sorted({demo.source for demo in demos})
    return {
        "dataset_id": dataset_id,
        "minari_version": minari.__version__,
        "algorithm_name": "learch-nav demonstrations: " + ", ".join(sources),
        "description": (
            f"{len(demos)} demonstrations of the learch-nav scenario "
            f"{demos[0].scenario.name!r} (sources: {', '.join(sources)}), exported by "
            f"{exporter}. Each episode's metadata carry the demonstration's record "
            f"under {RECORD}/ (learch-nav's docs/minari.md)."
        ),
        "requirements": ["learch-nav[gym]"],
        RECORD: {"format": FORMAT, "version": VERSION, "scenario": demos[0].scenario.name,
                 "scenario_hash": demos[0].scenario.content_hash},
    }


def export_dataset(demos: list[Demonstration], dataset_id: str, out: str | Path | None = None,
                   exporter: str = "learch-nav") -> Path:
    """Write ``demos`` (all of the id's scenario) as the Minari dataset ``dataset_id``, in the
    folder ``out`` (default: :func:`default_path`, where ``minari.load_dataset`` finds it);
    the folder's path. The dataset is written beside it and renamed into place whole; an
    existing folder is never overwritten. ``exporter`` names the program in the dataset's
    description."""
    minari_module()
    from minari.data_collector import EpisodeBuffer
    from minari.dataset.minari_storage import MinariStorage

    scenario, _, _ = parse_dataset_id(dataset_id)
    if not demos:
        raise DatasetError(f"--demos: no demonstrations of {scenario!r} to export")
    for demo in demos:
        if demo.scenario.name != scenario or demonstration_to_dict(demo)["scenario_path"]:
            raise DatasetError(f"{dataset_id}: a demonstration of {demo.scenario.name!r} "
                               f"({demo.scenario.source}) is not one of bundled {scenario!r}")
    records = [record_metadata(demo, f"{dataset_id}: the demonstration created {demo.created}")
               for demo in demos]
    target = Path(out) if out is not None else default_path(dataset_id)
    if target.exists():
        raise DatasetError(f"{target}: already exists (a dataset is never overwritten: delete "
                           "it or export another version, -v1, -v2, ...)")
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = target.parent / f".{target.name}.{os.getpid()}.tmp"
    env = gymnasium.make(env_id(scenario))
    try:
        (staging / "data").mkdir(parents=True)
        buffers = [EpisodeBuffer(seed=demo.seed, options={"start": np.asarray(demo.start)},
                                 **episode_arrays(demo, env)) for demo in demos]
        storage = MinariStorage.new(staging / "data", observation_space=env.observation_space,
                                    action_space=env.action_space, env_spec=env.spec,
                                    data_format="hdf5", jpeg_encoding=False)
        storage.update_metadata(_dataset_metadata(dataset_id, demos, exporter))
        storage.update_episodes(buffers)
        storage.update_episode_metadata(records)
        _fsync_tree(staging)
        os.replace(staging, target)
    finally:
        env.close()
        shutil.rmtree(staging, ignore_errors=True)
    if out is None:
        _add_namespace(dataset_id)
    return target


def _fsync_tree(folder: Path) -> None:
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            with open(path, "rb") as handle:
                os.fsync(handle.fileno())


def _add_namespace(dataset_id: str) -> None:
    """Minari's namespace metadata for the id's namespace, when it has none yet."""
    from minari.namespace import create_namespace, list_local_namespaces

    namespace = dataset_id.rsplit("/", 1)[0]
    if namespace not in list_local_namespaces():
        create_namespace(namespace, description="learch-nav demonstrations")


# -------------------------------------------------------------------------------------------
# Reading


def data_path(source: str | Path) -> Path:
    """The folder with ``metadata.json`` of a dataset given as a path (the dataset's folder or
    its ``data`` folder) or as an id in Minari's local datasets; :class:`DatasetError` when
    there is none."""
    path = Path(source)
    if path.is_dir():
        for candidate in (path / "data", path):
            if (candidate / "metadata.json").is_file():
                return candidate
        raise DatasetError(f"{source}: not a Minari dataset (no data/metadata.json in it)")
    if path.exists():
        raise DatasetError(f"{source}: not a Minari dataset (a file, not a dataset's folder)")
    if _MINARI_ID.fullmatch(str(source)):
        local = default_path(str(source)) / "data"
        if (local / "metadata.json").is_file():
            return local
        raise DatasetError(f"{source}: no such folder, and no such dataset among the local "
                           f"Minari datasets ({default_path('')}; datasets are never downloaded)")
    raise DatasetError(f"{short(str(source))}: no such folder or Minari dataset id")


def open_dataset(source: str | Path):
    """The ``minari.MinariDataset`` at ``source`` (:func:`data_path`), checked to be of a
    learch-nav environment; and the scenario's name."""
    minari = minari_module()
    folder = data_path(source)
    try:
        dataset = minari.MinariDataset(folder)
    except (ValueError, KeyError, TypeError, AssertionError, OSError,
            gymnasium.error.Error) as error:
        raise DatasetError(f"{source}: not a readable Minari dataset: {short(str(error))}") from None
    spec = dataset.env_spec
    found = _ENV_ID.fullmatch(spec.id) if spec is not None else None
    if found is None or found["scenario"] not in bundled_names():
        raise DatasetError(
            f"{source}: env_spec: {short(spec.id if spec else None)} is not a learch-nav "
            f"environment ({NAMESPACE}/<scenario>-v0, scenario one of {', '.join(bundled_names())})"
        )
    env = gymnasium.make(spec.id)
    try:
        for name, space in (("observation_space", env.observation_space),
                            ("action_space", env.action_space)):
            if getattr(dataset, name) != space:
                raise DatasetError(f"{source}: {name}: not {spec.id}'s (the dataset's episodes "
                                   "are of another environment, or of another version of it)")
    finally:
        env.close()
    return dataset, found["scenario"]


def record_document(metadata: dict[str, Any], where: str) -> dict[str, Any]:
    """The file mapping (docs/demonstrations.md) an episode's metadata carry (:func:`record_metadata`
    read back by Minari), in file order; :class:`DatasetError` without a record."""
    record = metadata.get(RECORD)
    if not isinstance(record, dict):
        raise DatasetError(f"{where}: no learch-nav record in the episode's metadata "
                           f"({RECORD}/...): not exported by learch-nav")
    record = _plain(record)
    nulls = record.pop(NULL_FIELDS, None)
    if not isinstance(nulls, str):
        raise DatasetError(f"{where}: {RECORD}/{NULL_FIELDS}: missing or not a string")
    doc = {}
    for field in nulls.split():
        if field in record:
            raise DatasetError(f"{where}: {RECORD}/{field}: both given and listed as null")
        doc[field] = None
    doc.update(record)
    order = {field: i for i, field in enumerate(FIELDS)}
    return dict(sorted(doc.items(), key=lambda item: order.get(item[0], len(order))))


def _plain(value: Any) -> Any:
    """HDF5's values as YAML's: numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    return value


def read_dataset(source: str | Path) -> list[Demonstration]:
    """Every demonstration of the dataset at ``source``, each checked as a file is, then
    against its episode (same scenario as the environment, actions = commands)."""
    dataset, scenario = open_dataset(source)
    demos = []
    for episode, metadata in _episodes(dataset, source):
        where = f"{source}: episode {episode.id}"
        demo = demonstration_from_dict(record_document(metadata, where), name=where)
        if demo.scenario.name != scenario:
            raise DatasetError(f"{where}: scenario: {demo.scenario.name!r}, not the dataset "
                               f"environment's ({env_id(scenario)})")
        _check_actions(where, episode.actions, demo)
        demos.append(demo)
    return demos


def _episodes(dataset, source: str | Path) -> list[tuple[Any, dict[str, Any]]]:
    """Every episode of ``dataset`` with its metadata; a data file that Minari cannot read
    (missing, cut, not HDF5) is one line."""
    try:
        metadatas = list(dataset.storage.get_episode_metadata(dataset.episode_indices))
        episodes = list(dataset.iterate_episodes())
    except UserError:
        raise
    except (ValueError, KeyError, TypeError, AssertionError, OSError) as error:
        raise DatasetError(f"{source}: the episodes cannot be read: {short(str(error))}") from None
    if len(metadatas) != len(episodes):  # pragma: no cover - Minari reads both from one file
        raise DatasetError(f"{source}: {len(episodes)} episodes but {len(metadatas)} metadata")
    return list(zip(episodes, metadatas))


def _check_actions(where: str, actions: Any, demo: Demonstration) -> None:
    commands = demo.scenario.commands
    expected = [commands.index(command) for command in demo.commands]
    got = np.asarray(actions).reshape(-1).tolist()
    if got == expected:
        return
    if len(got) != len(expected):
        raise DatasetError(f"{where}: actions: {len(got)} of them, but the record has "
                           f"{len(expected)} commands")
    tick = next(i for i, (a, b) in enumerate(zip(got, expected)) if a != b)
    raise DatasetError(f"{where}: actions: action {got[tick]} at step {tick}, but the record's "
                       f"command is {demo.commands[tick]!r} (action {expected[tick]})")


def dataset_summary(source: str | Path) -> dict[str, Any]:
    """Id, environment, episodes and steps of the dataset at ``source`` (for messages)."""
    dataset, scenario = open_dataset(source)
    return {"dataset_id": dataset.spec.dataset_id, "env_id": env_id(scenario),
            "episodes": dataset.total_episodes, "steps": dataset.total_steps}


__all__ = [
    "DATASET_ID", "EXTRA", "INFO_KEYS", "NULL_FIELDS", "RECORD", "DatasetError", "data_path",
    "dataset_summary", "default_path", "episode_arrays", "export_dataset", "minari_module",
    "open_dataset", "parse_dataset_id", "read_dataset", "record_document", "record_metadata",
]
