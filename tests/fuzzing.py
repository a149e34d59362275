"""Seeded malformed files for the file loaders, and the harness that feeds them to a loader.

Used by tests/test_fuzz.py (a few hundred files per loader) and scripts/fuzz.py (thousands).
Case ``i`` of loader ``L`` under seed ``S`` is a pure function of ``(S, L, i)``: a failure is
reproduced with ``scripts/fuzz.py --loader L --seed S --case i --show``.

A case starts from a good file (a bundled scenario, a demonstration of one) and applies one to
three mutations: truncation, byte flips, junk and non-UTF-8 bytes, a field set to a value of
the wrong type (huge and negative numbers, NaN/inf, deep nesting, long strings, dates, tags,
anchors), huge or odd maps, unknown and duplicate keys, YAML tags, aliases, several documents.
Model files also get ``absurd`` cases (:data:`ABSURD_LEARCH`, :data:`ABSURD_BASELINE`): sizes
and values beyond every limit of a model file (empty rounds by the million, arrays of zeros,
rounds of 300,000 stumps, 1e308 weights, costs that would overflow, 5 MB values).

Every outcome must be a :class:`~learch.core.errors.UserError` whose message is one line that
starts with the file's name, or a valid object; each within :data:`CASE_SECONDS` of CPU time
and :data:`CASE_BYTES` of memory growth (tracemalloc's peak).

To fuzz another loader, add a :class:`Loader` to :data:`LOADERS`: its ``seeds`` return good
files as bytes, ``load(data, name)`` reads one, ``valid(obj)`` checks a result, ``extra``
names mutations of its own (:data:`EXTRA_MUTATIONS`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import random
import signal
import tempfile
import time
import tracemalloc
import zlib
from pathlib import Path
from typing import Any, Callable

import yaml

from learch.core.errors import UserError
from learch.core.limits import MAX_AGENTS, MAX_HEIGHT, MAX_HORIZON, MAX_WIDTH
from learch.core.scenario import Scenario, bundled_dir, bundled_names, load_scenario, parse_scenario
from learch.core.world import initial_world
from learch.demos.files import ANYWHERE, Demonstration, dumps, loads

CASE_SECONDS = 2.0
"""CPU seconds one file may take, at most (the bound of the hardening issue; the slowest
refusals, models of 10,001 rounds or 102,000 stumps, took 1.0-1.5 s on a loaded machine)."""
CASE_BYTES = 300 * 2**20
"""Memory one file may add at its peak (tracemalloc), at most (the same issue's bound)."""
WATCHDOG_SECONDS = 20
"""Wall-clock seconds after which a case is stopped and counted as a hang."""

OUTCOMES = ("one-line error", "traceback", "bad message", "hang/runaway", "loaded anyway")


# --------------------------------------------------------------------------------------------
# Loaders


@dataclasses.dataclass(frozen=True)
class Loader:
    name: str
    seeds: Callable[[Path], list[bytes]]
    """Good files (bytes); the argument is a scratch folder for files they refer to."""
    load: Callable[[bytes, str], Any]
    valid: Callable[[Any], bool]
    extra: tuple[str, ...] = ()
    """Mutations of :data:`EXTRA_MUTATIONS` this loader's files also get."""


def _scenario_seeds(folder: Path) -> list[bytes]:
    files = [(bundled_dir() / f"{name}.yaml").read_bytes() for name in bundled_names()]
    doc = yaml.safe_load(files[0])
    files.append(json.dumps(doc).encode())  # JSON is YAML too
    return files


def _scenario_valid(scenario: Any) -> bool:
    return (isinstance(scenario, Scenario) and scenario.width <= MAX_WIDTH
            and scenario.height <= MAX_HEIGHT and len(scenario.agents) <= MAX_AGENTS
            and scenario.horizon <= MAX_HORIZON and initial_world(scenario) is not None)


_OWN_SCENARIO = """\
name: own
map: |
  .....
  .#...
  .....
robot: [0, 0]
waypoints: [[4, 2]]
horizon: 12
agents:
  - {name: pacer, start: [2, 1], motion: {type: script, moves: RRLL, loop: true}}
"""


def _demonstration_seeds(folder: Path) -> list[bytes]:
    from learch.expert.demonstrator import Demonstrator

    own = folder / "own.yaml"
    own.write_text(_OWN_SCENARIO)
    created = "2024-05-06T07:08:09+00:00"
    demos = [
        Demonstrator("direct").demonstrate(load_scenario("simple-dynamic"), seed=2, created=created),
        Demonstrator("smooth").demonstrate(load_scenario("trap"), seed=1, created=created),
        Demonstrator("direct").demonstrate(load_scenario(own), created=created),
    ]
    stops = Demonstration(scenario=load_scenario("gateway-yield"), start=(0, 0),
                          commands=("stop",) * 40, source="human", created=created)
    demos.append(stops)  # an episode that ends at the horizon
    return [dumps(d) for d in demos] + [dumps(demos[0], "json"), dumps(demos[2], "json")]


def _demonstration_valid(demo: Any) -> bool:
    return isinstance(demo, Demonstration) and len(demo.commands) <= demo.scenario.horizon


def _load_demonstration(data: bytes, name: str) -> Demonstration:
    # Half the files are read as the loader's default does (a recorded path is followed only
    # into the bundled folder: one neutral error elsewhere); the other half as files a person
    # named on their own command line (ANYWHERE).
    folders = () if zlib.crc32(data) % 2 else ANYWHERE
    return loads(data, name=name, scenario_folders=folders)


def _model_seeds(folder: Path) -> list[bytes]:
    from learch.expert.demonstrator import Demonstrator
    from learch.learn import BehaviourCloning, Learch

    scenario = load_scenario("simple-dynamic")
    demos = [Demonstrator("direct").demonstrate(scenario, seed=s) for s in range(2)]
    files = []
    for n_steps, cost in ((1, "indexed"), (3, "shared")):
        path = Learch(n_steps=n_steps, n_iter=3, cost=cost).fit(demos).save(folder / f"m{n_steps}.json")
        files.append(path.read_bytes())
    files.append(BehaviourCloning().fit(demos).save(folder / "bc.json").read_bytes())
    return files


def _load_model(data: bytes, name: str) -> Any:
    import tempfile as _tempfile

    from learch.commands.eval import load_model

    # Read from the scratch folder as the working directory, so messages name the file as given.
    with _tempfile.TemporaryDirectory() as scratch, contextlib.chdir(scratch):
        Path(name).write_bytes(data)
        return load_model(Path(name))


def _model_valid(model: Any) -> bool:
    from learch.learn import BehaviourCloning, Learch

    if isinstance(model, BehaviourCloning):
        return True
    return isinstance(model, Learch) and 1 <= model.n_steps <= 5


# --------------------------------------------------------------------------------------------
# Absurd model files: sizes and values beyond every limit (learch.core.limits, "Model files")

_LONG = "v" * 5_000_000
"""A 5 MB value: a message quoting it whole would be 5 MB long."""


def _placeholder(doc: dict, path: tuple, raw: str) -> bytes:
    """``doc`` as JSON with the value at ``path`` replaced by the raw text ``raw``."""
    _set(doc, path, "@@raw@@")
    return json.dumps(doc).replace('"@@raw@@"', raw).encode()


def _empty_rounds(doc: dict, count: int) -> bytes:
    return _placeholder(doc, ("rounds",), "[" + "{}," * (count - 1) + "{}]")


def _zeros(doc: dict, count: int) -> bytes:
    return _placeholder(doc, ("rounds", 0, "threshold"), "[" + "0," * (count - 1) + "0]")


def _wide_round(doc: dict, count: int) -> dict:
    """Round 0 with ``count`` consistent stumps (weights summing to 1 per step)."""
    shares = doc["n_steps"] if doc["params"].get("cost") == "shared" else 1
    doc["rounds"][0] = {"eta": doc["rounds"][0]["eta"], "feature": [0] * count,
                        "threshold": [0.5] * count, "left": [1.0] * count,
                        "right": [-1.0] * count, "weight": [shares / count] * count}
    return doc


def _many_rounds(doc: dict, count: int) -> dict:
    doc["rounds"] = [doc["rounds"][0]] * count
    record = dict(doc["history"][0], updated=True)
    doc["history"] = [dict(record, iteration=i + 1) for i in range(count)]
    return doc


def _long_history(doc: dict, count: int) -> dict:
    record = dict(doc["history"][0], updated=False)
    doc["history"] = doc["history"] + [dict(record, iteration=len(doc["history"]) + i + 1)
                                       for i in range(count)]
    return doc


def _overflowing(doc: dict) -> dict:
    """Rounds each fine alone whose stumps all push one way: S reaches 100 * 8 = 800."""
    doc["params"].update(step_size=100.0, cost="indexed")
    doc = _wide_round(doc, 1)
    doc["rounds"][0]["eta"] = 100.0
    return _many_rounds(doc, 8)


def _set_value(path: tuple, value: Any) -> Callable[[dict], dict]:
    def edit(doc: dict) -> dict:
        _set(doc, path, value)
        return doc
    return edit


def _all(key: str, value: float) -> Callable[[dict], dict]:
    def edit(doc: dict) -> dict:
        doc["rounds"][0][key] = [value] * len(doc["rounds"][0][key])
        return doc
    return edit


ABSURD_LEARCH: list[tuple[str, Callable[[dict], Any], str]] = [
    # (name, edit of a good document -> document or bytes, the field the refusal names)
    ("30 MB of empty rounds", lambda d: _empty_rounds(d, 10_000_000), "too large"),
    ("49 MB of empty rounds", lambda d: _empty_rounds(d, 16_000_000), "too large"),
    ("30 MB array of zeros", lambda d: _zeros(d, 15_000_000), "too large"),
    ("1.3 M zeros", lambda d: _zeros(d, 1_300_000), "too large"),
    ("10,001 empty rounds", lambda d: _empty_rounds(d, 10_001), "rounds"),
    ("a round of 300,000 stumps", lambda d: _wide_round(d, 300_000), "too large"),
    ("a round of 50,000 stumps", lambda d: _wide_round(d, 50_000), "rounds[0].feature"),
    ("a round of n_stumps * N + 1 stumps", lambda d: _wide_round(d, 31), "rounds[0].feature"),
    ("10,001 rounds", lambda d: _many_rounds(_wide_round(d, 1), 10_001), "rounds: 10,001 rounds"),
    ("102,000 stumps in all", lambda d: _many_rounds(d, 3_400), "rounds: 102,000 stumps"),
    ("10,001 iterations", lambda d: _long_history(d, 10_001), "history"),
    ("costs that overflow", _overflowing, "rounds: the log-cost S"),
    ("weights of 1e308", _set_value(("rounds", 0, "weight", 0), 1e308), "rounds[0].weight[0]"),
    ("weights of -1e308", _set_value(("rounds", 0, "weight", 1), -1e308), "rounds[0].weight[1]"),
    ("weights all 0", _all("weight", 0.0), "rounds[0].weight"),
    ("weights all 1e-308", _all("weight", 1e-308), "rounds[0].weight"),
    ("eta -1e308", _set_value(("rounds", 0, "eta"), -1e308), "rounds[0].eta"),
    ("eta 1e308", _set_value(("rounds", 1, "eta"), 1e308), "rounds[1].eta"),
    ("threshold 1e308", _set_value(("rounds", 0, "threshold", 0), 1e308), "rounds[0].threshold[0]"),
    ("threshold NaN", _set_value(("rounds", 0, "threshold", 0), math.nan), "rounds[0].threshold[0]"),
    ("n_iter 1e12", _set_value(("params", "n_iter"), 10**12), "params.n_iter"),
    ("step_size 1e308", _set_value(("params", "step_size"), 1e308), "params.step_size"),
    ("n_stumps 300,000", _set_value(("params", "n_stumps"), 300_000), "params.n_stumps"),
    ("step_dim 1e12", _set_value(("step_dim",), 10**12), "step_dim"),
    ("n_instances 1e29", _set_value(("n_instances",), 10**29), "n_instances"),
    ("history eta 1e308", _set_value(("history", 0, "eta"), 1e308), "history[0].eta"),
    ("classifier error 7", _set_value(("history", 0, "classifier_error"), 7.0),
     "history[0].classifier_error"),
    ("iteration 0", _set_value(("history", 0, "iteration"), 0), "history[0].iteration"),
    ("a 5 MB version", _set_value(("version",), _LONG), "version"),
    ("a 5 MB feature set", _set_value(("feature_set",), _LONG), "feature_set"),
    ("a 5 MB loss", _set_value(("loss",), _LONG), "loss"),
    ("a 5 MB parameter value", _set_value(("params", "safety"), _LONG), "params.safety"),
    ("a 5 MB unknown key", _set_value((_LONG,), 1), "unknown key"),
]
"""Absurd LEARCH model files: each must be refused with one short line naming the field."""

ABSURD_BASELINE: list[tuple[str, Callable[[dict], Any], str]] = [
    ("C -1", _set_value(("C",), -1), "C"),
    ("C not a number", _set_value(("C",), "strong"), "C"),
    ("n_examples -1", _set_value(("n_examples",), -1), "n_examples"),
    ("n_examples not a number", _set_value(("n_examples",), "many"), "n_examples"),
    ("training_agreement 7.0", _set_value(("training_agreement",), 7.0), "training_agreement"),
    ("training_agreement not a number", _set_value(("training_agreement",), "high"),
     "training_agreement"),
    ("coefficient 1e308", _set_value(("coef", 0), 1e308), "coef[0]"),
    ("mean 1e308", _set_value(("mean", 1), 1e308), "mean[1]"),
    ("scale 1e-308", _set_value(("scale", 2), 1e-308), "scale[2]"),
    ("intercept 1e308", _set_value(("intercept",), 1e308), "intercept"),
    ("100,000 coefficients", lambda d: dict(d, mean=[0.0] * 100_000, scale=[1.0] * 100_000,
                                            coef=[0.0] * 100_000), "mean"),
    ("a 5 MB version", _set_value(("version",), _LONG), "version"),
    ("a 5 MB random_state", _set_value(("random_state",), _LONG), "random_state"),
    ("a 5 MB unknown key", _set_value((_LONG,), 1), "unknown key"),
]
"""Absurd behaviour-cloning files, as :data:`ABSURD_LEARCH`."""


def absurd_model(seeds: list[bytes], name: str) -> tuple[bytes, str]:
    """The absurd model file ``name`` of :data:`ABSURD_LEARCH` or :data:`ABSURD_BASELINE`
    (made from a good seed of the right kind, N = 3 step-shared for LEARCH) and its field."""
    for table, seed in ((ABSURD_LEARCH, seeds[1]), (ABSURD_BASELINE, seeds[2])):
        for case_name, edit, field in table:
            if case_name == name:
                made = edit(json.loads(seed))
                return (made if isinstance(made, bytes) else json.dumps(made).encode()), field
    raise KeyError(name)


def _absurd(rng: random.Random, data: bytes) -> bytes:
    """One absurd size or value of a model file (the model loader only); the seed is kept
    when it is no model file."""
    text = data.decode("utf-8")
    doc = json.loads(text)
    table = ABSURD_BASELINE if "coef" in doc else ABSURD_LEARCH
    if "rounds" in doc and len(doc["rounds"]) < 2:
        return data
    name, edit, _ = rng.choice(table)
    made = edit(doc)
    return made if isinstance(made, bytes) else json.dumps(made).encode()


# --------------------------------------------------------------------------------------------
# Uploads through the app's gate (learch_app.store.AppState.upload): parser differentials, server files

SECRET_LINE = "TOP-SECRET first line of a server file"
"""The first line of a file on the server that uploads name; no answer may quote it."""
DIFFERENTIALS = {"created": "2024-02-30", "scenario_hash": "=", "seed": "1:40"}
"""Values the loader's parser and PyYAML's SafeLoader read differently (an impossible date,
YAML 1.1's value key, a sexagesimal number): the gate once ran on the other reading."""
_UPLOAD: dict[str, Any] = {}


def _upload_seeds(folder: Path) -> list[bytes]:
    """Good uploads, and uploads naming a server file, a missing file and paths too long for a
    file system as their ``scenario_path``, each with one value two YAML readings disagree
    on (unquoted)."""
    from learch_app.store import AppState
    from learch.demos.files import demonstration_to_dict
    from learch.expert.demonstrator import Demonstrator

    secret = folder / "secret.txt"
    secret.write_text(SECRET_LINE + "\n")
    _UPLOAD["state"] = AppState(folder / "upload-data")
    demo = Demonstrator("direct").demonstrate(load_scenario("simple-dynamic"), seed=2,
                                             created="2024-05-06T07:08:09+00:00")
    files = _demonstration_seeds(folder)[:2]
    paths = [secret, folder / "missing.yaml", folder / ("x" * 300) / "s.yaml",
             "/" + "y" * 5000, folder / "upload-data" / ("z" * 256 + ".yaml")]
    for index, path in enumerate(paths):
        doc = dict(demonstration_to_dict(demo), scenario="not-bundled", scenario_path=str(path))
        field = sorted(DIFFERENTIALS)[index % len(DIFFERENTIALS)]
        files.append("".join(f"{key}: {DIFFERENTIALS[field] if key == field else json.dumps(v)}\n"
                             for key, v in doc.items()).encode())
    return files


def _load_upload(data: bytes, name: str) -> Any:
    from learch.core.errors import UserError as _UserError

    try:
        return _UPLOAD["state"].upload(name, data)
    except _UserError as error:
        if "TOP-SECRET" in str(error):
            raise AssertionError(f"the answer quotes a server file: {str(error)[:200]}") from None
        raise


def _upload_valid(entry: Any) -> bool:
    from learch_app.store import DemoEntry

    return isinstance(entry, DemoEntry) and entry.demo.scenario.name != "not-bundled"


LOADERS: dict[str, Loader] = {
    "model": Loader("model", _model_seeds, _load_model, _model_valid, extra=("absurd",)),
    "scenario": Loader("scenario", _scenario_seeds,
                       lambda data, name: parse_scenario(data, source=name), _scenario_valid),
    "demonstration": Loader("demonstration", _demonstration_seeds, _load_demonstration,
                            _demonstration_valid),
    "upload": Loader("upload", _upload_seeds, _load_upload, _upload_valid),
}


# --------------------------------------------------------------------------------------------
# Mutations

EVIL = [
    "~", "''", "true", "no", "0", "-1", "-7", "3.5", "1e400", "-1e400", ".nan", ".inf", "-.inf",
    "9" * 31, "-" + "9" * 40, "9" * 5000, "0x" + "F" * 40, "1:2:3:4:5:6:7:8:9", "0b" + "1" * 100,
    "[]", "{}", "[1, 2, 3]", "[1, 2]", "[-1, -1]", "[1000000, 5]", "[1.5, 2]", "[true, false]",
    '["1", "2"]', "[[1, 2]]", "[[[1]], 2]", "{a: 1}", "{x: 1, y: 2}", "[1, " + "9" * 400 + "]",
    "'" + "x" * 5000 + "'", '"\\x00"', '"\\ud800"', "'\u202e\u0301'", '"\\e\\a"',
    "2024-13-45", "9999-12-31T23:59:59-14:00", "0001-01-01T00:00:00+14:00", "2024-05-06",
    "!!float abc", "!!timestamp 'nope'", "!!binary aGVsbG8=", "!!set {a, b}", "!!omap [{a: 1}]",
    "!!python/object/apply:os.system ['true']", "!!python/name:os.system", "! 1", "!custom x",
    "!!int 99", "!!str 1", "&a [1, 2]", "*a", "<<", "=", "{<<: {a: 1}}",
    "[" * 51 + "]" * 51, "[" * 2000 + "]" * 2000, "{a: " * 60 + "1" + "}" * 60,
    "[" + ", ".join(["0"] * 25000) + "]", "[" + ", ".join(["[0, 0]"] * 1200) + "]",
    "up", "stop", "left", "script", "ahead", "UUUU", "UDX", "S" * 20000, "U" * 1001,
    "/etc/passwd", "/dev/zero", "/proc/self/mem", "../../../../etc/passwd", "/", ".",
    "'" + "/a" * 2600 + "'", "'" + "a" * 300 + "'", '"/tmp/\\0x"', '"a\\tb"',
]


def _paths(doc: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path into ``doc`` (mappings by key, lists by index)."""
    paths = [prefix] if prefix else []
    if isinstance(doc, dict):
        for key, value in doc.items():
            paths += _paths(value, prefix + (key,))
    elif isinstance(doc, list):
        for i, value in enumerate(doc[:6]):
            paths += _paths(value, prefix + (i,))
    return paths


def _set(doc: Any, path: tuple, value: Any) -> None:
    for step in path[:-1]:
        doc = doc[step]
    doc[path[-1]] = value


def _dump(doc: Any, raw: dict[str, str], as_json: bool) -> bytes:
    """``doc`` as YAML (or JSON) with each placeholder replaced by its raw text."""
    text = json.dumps(doc) if as_json else yaml.safe_dump(doc, sort_keys=False, width=10**9)
    for token, value in raw.items():
        for quoted in (f'"{token}"', f"'{token}'", token):
            text = text.replace(quoted, value)
    return text.encode("utf-8", "surrogatepass")


def _map(rng: random.Random) -> list[str]:
    width = rng.choice([0, 1, 2, 7, 199, 200, 201, 1000, 5000])
    height = rng.choice([0, 1, 3, 199, 200, 201, 600])
    if width * height > 2_000_000:
        height = max(1, 2_000_000 // max(width, 1))
    chars = rng.choice([".", ".#", ".#", ".#x", ". \t#"])
    rows = ["".join(rng.choice(chars) for _ in range(min(width, 8))) * (width // 8 + 1)
            for _ in range(min(height, 5))]
    rows = [rows[i % len(rows)][:width] if rows else "" for i in range(height)]
    if rows and rng.random() < 0.2:
        rows[rng.randrange(len(rows))] += "."  # ragged
    return rows


_FAST = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _structured(rng: random.Random, data: bytes) -> bytes:
    """Set fields to wrong-typed, huge or odd values (the file stays parseable, mostly)."""
    text = data.decode("utf-8")
    as_json = text.lstrip().startswith("{")
    try:
        doc = yaml.load(text, Loader=_FAST)  # a good seed file: no aliases to expand
    except (yaml.YAMLError, ValueError):  # a parser differential of the upload seeds
        from learch.core.parsing import parse_yaml

        doc = parse_yaml(text)
    raw: dict[str, str] = {}
    for n in range(rng.choice([1, 1, 2, 3])):
        choice = rng.random()
        token = f"@@evil{n}@@"
        if choice < 0.1 and "map" in doc:
            rows = _map(rng)
            doc["map"] = token
            raw[token] = (json.dumps("\n".join(rows) + "\n") if as_json else
                          "|" + "".join(f"\n  {row}" for row in rows) if rows else "''")
            continue
        if choice < 0.2 and "commands" in doc and "ticks" in doc:
            count = rng.choice([0, 29, 30, 31, 39, 40, 41, 250, 999, 1000, 1001, 20000])
            doc["commands"], doc["ticks"] = rng.choice("SUDLR") * count, count
            continue
        if choice < 0.3:
            key = rng.choice(["colour", "name", "agents", "horizon", "scenario", "final", 7, None])
            doc[token] = 1
            raw[token] = json.dumps(str(key)) if as_json else str(key)
            continue
        paths = _paths(doc)
        if not paths:
            break
        path = rng.choice(paths)
        _set(doc, path, token)
        raw[token] = rng.choice(EVIL) if not as_json else rng.choice(
            ["null", "true", "-1", "1e999", "NaN", "Infinity", "9" * 5000, "[]", "{}",
             "[1, 2]", '"' + "x" * 5000 + '"', "[" * 3000 + "]" * 3000, '"2024-13-45"',
             '{"a": 1, "a": 2}', '"/etc/passwd"', '"' + "S" * 20000 + '"', "0.5"])
    return _dump(doc, raw, as_json and rng.random() < 0.9)


def _truncate(rng: random.Random, data: bytes) -> bytes:
    return data[: rng.randrange(len(data) + 1)]


def _flip(rng: random.Random, data: bytes) -> bytes:
    out = bytearray(data)
    for _ in range(rng.choice([1, 2, 5, 20])):
        if out:
            out[rng.randrange(len(out))] = rng.randrange(256)
    return bytes(out)


def _junk(rng: random.Random, data: bytes) -> bytes:
    junk = rng.choice([
        bytes(rng.randrange(256) for _ in range(rng.choice([1, 16, 300]))),
        b"\xff\xfe", b"\xc3\x28", b"\xed\xa0\x80", b"\x00", b"\x1b[31m", "\u00e9\u2028".encode(),
        b"\r\n", b"\t", b"\xef\xbb\xbf", b"%YAML 1.1\n---\n", b"\n---\n", b"\n...\n",
    ])
    at = rng.randrange(len(data) + 1)
    return data[:at] + junk + data[at:]


def _keys(rng: random.Random, data: bytes) -> bytes:
    """A duplicate or unknown key, a tag, an anchor and alias, or a second document."""
    text = data.decode("utf-8", "replace")
    first = text.split(":", 1)[0].strip("{\" \n")
    return rng.choice([
        lambda: text + f"{first}: again\n",
        lambda: text + "speed: 3\n",
        lambda: text.replace(": ", ": !!python/object:os.system ", 1),
        lambda: text.replace(": ", ": !custom ", 1),
        lambda: text.replace(": ", ": !!str ", rng.randrange(1, 4)),
        lambda: "base: &a [1, 2]\n" + text + "copy: *a\n",
        lambda: text.replace(": ", ": &x ", 1) + "again: *x\n",
        lambda: text + "---\n" + text,
        lambda: text.replace("\n", "\r\n"),
        lambda: text.replace("  ", "\t", 1),
    ])().encode("utf-8", "surrogatepass")


def _whole(rng: random.Random, data: bytes) -> bytes:
    """A file replaced whole: binary junk, laughs, deep nesting, a huge file, odd documents."""
    kind = rng.randrange(8)
    if kind == 0:
        return bytes(rng.randrange(256) for _ in range(rng.choice([0, 1, 64, 4096])))
    if kind == 1:
        lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
        lines += [f"{chr(98 + i)}: &{chr(98 + i)} [" + ",".join([f"*{chr(97 + i)}"] * 9) + "]"
                  for i in range(rng.choice([3, 8, 20]))]
        return ("\n".join(lines) + "\n").encode()
    if kind == 2:
        depth = rng.choice([50, 51, 200, 5000, 200_000])
        return ("[" * depth + "]" * depth).encode() if rng.random() < 0.5 else \
            ("a:\n" + "".join(" " * (i + 1) + "a:\n" for i in range(min(depth, 1000)))).encode()
    if kind == 3:
        return data + b"#" + b"x" * (1_000_001 - len(data)) + b"\n"
    if kind == 4:
        return rng.choice([b"~\n", b"[]\n", b"42\n", b"'text'\n", b"---\n---\n", b"{}\n", b"- a\n"])
    if kind == 5:
        return ("[" + ",".join(["1"] * rng.choice([9_999, 10_001, 90_000])) + "]").encode()
    if kind == 6:
        return ("{" + ",".join(f'"k{i}": {i}' for i in range(30_000)) + "}").encode()
    return data.replace(b"\n", b"\n" + b" " * rng.randrange(1, 4), 1)


MUTATIONS: dict[str, Callable[[random.Random, bytes], bytes]] = {
    "structured": _structured, "truncate": _truncate, "flip": _flip, "junk": _junk,
    "keys": _keys, "whole": _whole,
}
_WEIGHTS = {"structured": 6, "truncate": 2, "flip": 2, "junk": 1, "keys": 2, "whole": 1}
EXTRA_MUTATIONS: dict[str, tuple[Callable[[random.Random, bytes], bytes], int]] = {
    "absurd": (_absurd, 4),
}
"""Mutations for some loaders only (:attr:`Loader.extra`), with their weights; applied to a
good seed only, as ``structured``."""


def case(seeds: list[bytes], seed: int, loader: str, index: int) -> tuple[bytes, list[str]]:
    """The file of case ``index`` and the names of the mutations that made it."""
    rng = random.Random(f"{seed}:{loader}:{index}")
    data = seeds[rng.randrange(len(seeds))]
    weights = dict(_WEIGHTS)
    weights.update({name: EXTRA_MUTATIONS[name][1] for name in LOADERS[loader].extra}
                   if loader in LOADERS else {})
    names = rng.choices(list(weights), weights=list(weights.values()), k=rng.choice([1, 1, 2, 3]))
    applied = []
    for name in names:
        if name in ("structured", *EXTRA_MUTATIONS) and applied:
            continue  # only a good seed is parsed here (a mutated one may be a bomb)
        mutate = MUTATIONS[name] if name in MUTATIONS else EXTRA_MUTATIONS[name][0]
        data = mutate(rng, data)
        applied.append(name)
    return data, applied


# --------------------------------------------------------------------------------------------
# Running


@dataclasses.dataclass
class Result:
    outcome: str
    seconds: float
    peak_bytes: int
    detail: str = ""


class _Watchdog(BaseException):
    """Raised by the alarm in a case that runs away (not an Exception: no loader catches it)."""


@contextlib.contextmanager
def _watchdog(seconds: int):
    if not hasattr(signal, "SIGALRM"):  # pragma: no cover - no alarms on this platform
        yield
        return

    def ring(signum, frame):
        raise _Watchdog()

    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def run_one(loader: Loader, data: bytes, name: str) -> Result:
    """Feed one file to ``loader`` and sort the outcome into :data:`OUTCOMES`."""
    started = not tracemalloc.is_tracing()
    if started:
        tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    tracemalloc.reset_peak()
    cpu = time.process_time()
    outcome, detail = "", ""
    try:
        with _watchdog(WATCHDOG_SECONDS):
            result = loader.load(data, name)
        outcome = "loaded anyway" if loader.valid(result) else "traceback"
        detail = "" if outcome == "loaded anyway" else f"invalid object {type(result).__name__}"
    except _Watchdog:
        outcome, detail = "hang/runaway", f"still running after {WATCHDOG_SECONDS} s"
    except UserError as error:
        message = str(error)
        good = message.startswith(f"{name}: ") and "\n" not in message and "\r" not in message
        outcome = "one-line error" if good and len(message) <= 600 else "bad message"
        detail = message[:300]
    except Exception as error:  # noqa: BLE001 - what the fuzzer looks for
        outcome, detail = "traceback", f"{type(error).__name__}: {str(error)[:200]}"
    seconds = time.process_time() - cpu
    peak = tracemalloc.get_traced_memory()[1] - base
    if started:
        tracemalloc.stop()
    if outcome != "hang/runaway" and (seconds > CASE_SECONDS or peak > CASE_BYTES):
        detail = f"{seconds:.2f} s CPU, {peak / 2**20:.0f} MB peak ({outcome}: {detail})"
        outcome = "hang/runaway"
    return Result(outcome, seconds, peak, detail)


def run(loader_name: str, count: int, seed: int, folder: Path | None = None,
        on_result: Callable[[int, list[str], Result], None] | None = None) -> dict[str, int]:
    """Run ``count`` cases of one loader; the number of each outcome."""
    loader = LOADERS[loader_name]
    with contextlib.ExitStack() as stack:
        if folder is None:
            folder = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        seeds = loader.seeds(folder)
        counts = dict.fromkeys(OUTCOMES, 0)
        tracemalloc.start()
        try:
            for index in range(count):
                data, names = case(seeds, seed, loader_name, index)
                result = run_one(loader, data, f"case{index}.{'yaml' if index % 3 else 'json'}")
                counts[result.outcome] += 1
                if on_result is not None:
                    on_result(index, names, result)
        finally:
            tracemalloc.stop()
    return counts


# --------------------------------------------------------------------------------------------
# The largest files within every limit


def worst_case_scenario() -> str:
    """A scenario at every limit of :mod:`learch.core.limits`: a 200x200 map, 400 agents (200
    scripted with 1,000-letter looping scripts, one in each column, and 200 ``ahead`` agents
    that yield and re-enter), horizon 1,000, 100 waypoints, 1,000 starts, 100-character names."""
    from learch.core import limits

    width, height = limits.MAX_WIDTH, limits.MAX_HEIGHT
    rows = ["." * width for _ in range(height)]
    script = "U" * (height - 1) + "D" * (height - 1)
    script += "S" * (limits.MAX_SCRIPT - len(script))
    agents = []
    for k in range(limits.MAX_AGENTS):
        name = f"agent-{k:03d}".ljust(limits.MAX_NAME, "x")
        j = k // 2
        if k % 2 == 0:  # scripted, each in a column of its own (every column of the map)
            start, motion = [j % width, 0], f"{{type: script, moves: {script}, loop: true}}"
        else:  # rows 1..199 (then row 1 again, further right), clear of the robot's starts
            start, motion = [150 + j % 40 + 5 * (j // (height - 1)), 1 + j % (height - 1)], \
                "{type: ahead, direction: right, yields: true, respawn: true}"
        agents.append(f"  - name: {name}\n    start: {start}\n    motion: {motion}\n")
    starts = [[x, y] for x in range(101, 141) for y in range(100, 125)][: limits.MAX_STARTS]
    waypoints = [[width - 1, y] for y in range(height - limits.MAX_WAYPOINTS, height)]
    return (f"name: {'w' * limits.MAX_NAME}\nmap: |\n" + "".join(f"  {row}\n" for row in rows)
            + f"starts: {json.dumps(starts)}\nwaypoints: {json.dumps(waypoints)}\n"
            + f"horizon: {limits.MAX_HORIZON}\nagents:\n" + "".join(agents))


def worst_case_demonstration(scenario: Scenario) -> Demonstration:
    """A demonstration of as many commands as the scenario's horizon, the robot pacing."""
    pattern = ("up",) * 50 + ("down",) * 50
    commands = (pattern * (scenario.horizon // len(pattern) + 1))[: scenario.horizon]
    return Demonstration(scenario=scenario, start=scenario.starts[0], commands=commands,
                         source="human", created="2024-05-06T07:08:09+00:00")
