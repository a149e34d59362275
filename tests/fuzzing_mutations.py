"""The mutations of tests/fuzzing.py: truncation, byte flips, junk and non-UTF-8 bytes, wrong
types and values in the fields of a good file, odd maps, unknown and duplicate keys, whole-file
oddities (tags, aliases, several documents). Each is ``mutate(rng, data) -> data``."""

from __future__ import annotations

import json
import random
from typing import Any, Callable

import yaml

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
