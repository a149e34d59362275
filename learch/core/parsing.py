"""Reading user files safely: YAML and JSON in bounded time and memory, one-line errors.

Every file learch-nav reads from a user (scenarios, demonstrations, models, uploads) is parsed
here (docs/scenarios.md, "Limits"). The YAML reader is PyYAML's event parser (libyaml when
present) under a small composer of its own that builds plain values directly and refuses what
no learch-nav file needs and what makes a small file expensive:

* anchors and aliases (``&a``/``*a``: the "billion laughs" of nested aliases);
* tags (``!!float``, ``!!timestamp``, ``!custom``); a date or time reads as a string;
* merge keys (``<<`` reads as a plain key) and duplicate keys (YAML lets the last one win);
* more than :data:`MAX_DEPTH` levels of nesting, :data:`MAX_NODES` values, :data:`MAX_BYTES`
  bytes, or an integer of more than :data:`MAX_INT_DIGITS` digits.

JSON goes through :func:`json.loads` with the same limits. :func:`load_yaml` and
:func:`load_json` raise the caller's :class:`~learch.core.errors.UserError` subclass with one
line naming the file (and the line and column when the parser knows them); every exception of
the parser becomes that error. :func:`parse_yaml` and :func:`parse_json` raise
:class:`Malformed` instead, for callers that word the message themselves.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import yaml
from yaml.events import (
    AliasEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
    StreamEndEvent,
)
from yaml.nodes import ScalarNode

from learch.core.errors import UserError, short
from learch.core.fileio import os_problem, shown_path

try:  # libyaml's parser: the same events, far faster
    from yaml.cyaml import CParser as _EventParser
except ImportError:  # pragma: no cover - PyYAML built without libyaml
    _EventParser = None

logger = logging.getLogger(__name__)

MAX_BYTES = 1_000_000
"""Largest file read, in bytes."""
MAX_DEPTH = 50
"""Deepest nesting of lists and mappings."""
MAX_NODES = 10_000
"""Most values (scalars, lists, mappings) in one YAML document."""
MAX_INT_DIGITS = 30
"""Longest integer literal, in digits."""


class Malformed(ValueError):
    """A file the parser cannot read: what is wrong and where (1-based line and column)."""

    def __init__(self, problem: str, line: int | None = None, column: int | None = None):
        super().__init__(problem)
        self.problem = " ".join(str(problem).split())[:200]
        self.line = line
        self.column = column

    @property
    def at(self) -> str:
        """`` at line L, column C`` (empty when the position is unknown)."""
        if self.line is None:
            return ""
        return f" at line {self.line}" + (f", column {self.column}" if self.column else "")


def decode(data: bytes | str, source: str, error: type[UserError] = UserError,
           max_bytes: int = MAX_BYTES, not_text: str = "not a UTF-8 text file") -> str:
    """The text of a file's bytes: at most ``max_bytes`` of strict UTF-8 (a leading BOM is
    dropped); ``error`` otherwise, its message ``<source>: <not_text>`` for bad bytes."""
    if isinstance(data, str):
        data = data.encode("utf-8", "surrogatepass")  # a lone surrogate fails to decode below
    if len(data) > max_bytes:
        raise error(f"{source}: file too large ({len(data):,} bytes, at most {max_bytes:,})")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise error(f"{source}: {not_text}") from None


def read_limited(path: str | Path, error: type[UserError] = UserError,
                 max_bytes: int = MAX_BYTES, source: str | None = None,
                 what: str = "file") -> bytes:
    """The bytes of the file ``path``, reading no more than ``max_bytes + 1`` of them;
    ``error`` naming ``source`` (default: the path) when it cannot be read or is larger, and
    ``<source>: no such <what>`` when there is none (the one existence check: a caller checks
    nothing first)."""
    source = str(path) if source is None else source
    try:
        with open(path, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except FileNotFoundError:
        raise error(f"{shown_path(source)}: no such {what}") from None
    except OSError as error_:
        raise error(f"{shown_path(source)}: cannot read file: {os_problem(error_)}") from None
    except ValueError:  # a NUL in the path
        raise error(f"{source}: cannot read file: not a valid path") from None
    if len(data) > max_bytes:
        raise error(f"{source}: file too large (more than {max_bytes:,} bytes)")
    return data


def load_yaml(data: bytes | str, source: str, error: type[UserError] = UserError,
              max_bytes: int = MAX_BYTES, label: str = "YAML") -> Any:
    """The plain value (dict, list, str, int, float, bool, None) of a YAML file's bytes;
    ``error`` with ``<source>: not valid <label> at line L, column C: <problem>``."""
    text = decode(data, source, error, max_bytes)
    try:
        return parse_yaml(text)
    except Malformed as problem:
        raise error(f"{source}: not valid {label}{problem.at}: {problem.problem}") from None


def load_json(data: bytes | str, source: str, error: type[UserError] = UserError,
              max_bytes: int = MAX_BYTES, label: str = "JSON") -> Any:
    """The plain value of a JSON file's bytes; ``error`` as :func:`load_yaml`."""
    text = decode(data, source, error, max_bytes)
    try:
        return parse_json(text)
    except Malformed as problem:
        raise error(f"{source}: not valid {label}{problem.at}: {problem.problem}") from None


# --------------------------------------------------------------------------------------------
# YAML


class _Resolver(yaml.resolver.Resolver):
    """YAML 1.1's plain-scalar types less timestamps, merge keys, ``=`` and ``!``/``&``/``*``
    (those read as strings)."""

    yaml_implicit_resolvers = {
        first: [(tag, regexp) for tag, regexp in resolvers if tag.rsplit(":", 1)[-1] not in
                ("timestamp", "merge", "value", "yaml")]
        for first, resolvers in yaml.resolver.Resolver.yaml_implicit_resolvers.items()
    }


class _Scalars(yaml.constructor.SafeConstructor):
    """PyYAML's own conversions of plain scalars (``0x1F``, ``1_000``, ``.inf``, ``yes``)."""


_RESOLVER = _Resolver()
_SCALARS = _Scalars()
_CONVERT = {
    "tag:yaml.org,2002:null": _SCALARS.construct_yaml_null,
    "tag:yaml.org,2002:bool": _SCALARS.construct_yaml_bool,
    "tag:yaml.org,2002:int": _SCALARS.construct_yaml_int,
    "tag:yaml.org,2002:float": _SCALARS.construct_yaml_float,
}


def _line_column(mark: Any) -> tuple[int | None, int | None]:
    if mark is None:
        return None, None
    return mark.line + 1, mark.column + 1


class _Composer:
    """Plain values from a stream of YAML events, refusing what the module docstring lists."""

    def __init__(self, text: str):
        if _EventParser is not None:
            self.events = _EventParser(text)
        else:  # pragma: no cover - pure-Python PyYAML
            self.events = yaml.SafeLoader(text)
        self.nodes = 0

    def refuse(self, problem: str, event: Any) -> Malformed:
        return Malformed(problem, *_line_column(getattr(event, "start_mark", None)))

    def document(self) -> Any:
        events = self.events
        events.get_event()  # stream start
        value = None
        if not events.check_event(StreamEndEvent):
            events.get_event()  # document start
            value = self.value(1)
            events.get_event()  # document end
        if not events.check_event(StreamEndEvent):
            raise self.refuse("more than one YAML document ('---')", events.peek_event())
        return value

    def value(self, depth: int) -> Any:
        event = self.events.get_event()
        if isinstance(event, AliasEvent):
            raise self.refuse("aliases (*name) are not supported", event)
        if event.anchor is not None:
            raise self.refuse("anchors (&name) are not supported", event)
        if event.tag is not None:
            raise self.refuse(f"tags such as {short(event.tag, 30)} are not supported", event)
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise self.refuse(f"more than {MAX_NODES:,} values", event)
        if depth > MAX_DEPTH:
            raise self.refuse(f"nested more than {MAX_DEPTH} levels deep", event)
        if isinstance(event, ScalarEvent):
            return self.scalar(event)
        if isinstance(event, SequenceStartEvent):
            items = []
            while not self.events.check_event(SequenceEndEvent):
                items.append(self.value(depth + 1))
            self.events.get_event()
            return items
        if isinstance(event, MappingStartEvent):
            return self.mapping(depth)
        raise self.refuse(f"unexpected {type(event).__name__}", event)  # pragma: no cover

    def mapping(self, depth: int) -> dict:
        mapping: dict = {}
        while not self.events.check_event(MappingEndEvent):
            key_event = self.events.peek_event()
            if not isinstance(key_event, (ScalarEvent, AliasEvent)):
                raise self.refuse("a key that is a list or a mapping", key_event)
            key = self.value(depth + 1)
            if key in mapping:
                raise self.refuse(f"duplicate key {short(key)}", key_event)
            mapping[key] = self.value(depth + 1)
        self.events.get_event()
        return mapping

    def scalar(self, event: ScalarEvent) -> Any:
        tag = _RESOLVER.resolve(ScalarNode, event.value, event.implicit)
        convert = _CONVERT.get(tag)
        if convert is None:
            return event.value
        if tag.endswith((":int", ":float")) and ":" in event.value:
            return event.value  # YAML 1.1's base 60 (1:40 is 100): a string, as YAML 1.2 reads it
        if tag.endswith(":int") and _int_digits(event.value) > MAX_INT_DIGITS:
            raise self.refuse(f"an integer of more than {MAX_INT_DIGITS} digits", event)
        try:
            return convert(ScalarNode(tag, event.value))
        except (ValueError, KeyError, OverflowError):
            raise self.refuse(f"cannot read {short(event.value)}", event) from None


def _int_digits(literal: str) -> int:
    """The digits of a YAML integer literal, without its sign, base prefix and underscores."""
    digits = literal.lstrip("+-").replace("_", "")
    return len(digits) - 2 if digits[:2].lower() in ("0x", "0o", "0b") else len(digits)


def parse_yaml(text: str) -> Any:
    """The plain value of one YAML document (``None`` when empty); :class:`Malformed` for
    anything the parser or the limits refuse."""
    try:
        return _Composer(text).document()
    except Malformed:
        raise
    except yaml.MarkedYAMLError as error:
        problem = error.problem or error.context or "invalid syntax"
        raise Malformed(problem, *_line_column(error.problem_mark or error.context_mark)) from None
    except yaml.YAMLError as error:  # a ReaderError: a character YAML does not allow
        raise Malformed(str(error).split("\n")[0] or type(error).__name__) from None
    except Exception as error:  # noqa: BLE001 - the parser's own failures become user errors
        logger.debug("YAML parser failed", exc_info=True)
        raise Malformed(f"the parser failed ({type(error).__name__})") from None


# --------------------------------------------------------------------------------------------
# JSON


class _Refused(Exception):
    """Raised from inside :func:`json.loads` by the hooks below."""


def _bounded_int(literal: str) -> int:
    if len(literal.lstrip("-")) > MAX_INT_DIGITS:
        raise _Refused(f"an integer of more than {MAX_INT_DIGITS} digits")
    return int(literal)


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict:
    mapping: dict = {}
    for key, value in pairs:
        if key in mapping:
            raise _Refused(f"duplicate key {short(key)}")
        mapping[key] = value
    return mapping


_CONTAINERS = frozenset({list, dict})


def _depth_at_most(value: Any, limit: int) -> bool:
    """Whether ``value`` nests no more than ``limit`` levels (level by level, iterative: any
    depth is safe; only the lists and mappings of each level are kept, and a list of numbers
    costs one pass in C: it was 70% of reading a 4 MB model file)."""
    level = [value] if type(value) is list or type(value) is dict else []
    depth = 0
    while level:
        depth += 1
        if depth > limit:
            return False
        below: list = []
        for item in level:
            children = item.values() if type(item) is dict else item
            if _CONTAINERS.isdisjoint(map(type, children)):  # numbers only: a pass in C
                continue
            below += [child for child in children if type(child) is list or type(child) is dict]
        level = below
    return True


def json_items(text: str) -> int:
    """An upper bound on the values (keys included) of a JSON text, counted without parsing
    it: one plus its commas, colons and opening brackets (every value is the whole document
    or follows one of them; an empty list or mapping counts twice, a mark inside a string
    once). A few passes over the text in C, no allocation."""
    return 1 + sum(text.count(mark) for mark in "[{,:")


def parse_json(text: str, max_nodes: int | None = None) -> Any:
    """The plain value of a JSON document; :class:`Malformed` for anything refused, and when
    :func:`json_items` is more than ``max_nodes`` (checked before anything is built).

    ``NaN`` and ``Infinity`` are read (the field checks refuse non-finite numbers).
    """
    if max_nodes is not None and json_items(text) > max_nodes:
        raise Malformed(f"more than {max_nodes:,} values (counting commas, colons and brackets)")
    try:
        value = json.loads(text, parse_int=_bounded_int, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as error:
        raise Malformed(error.msg, error.lineno, error.colno) from None
    except _Refused as error:
        raise Malformed(str(error)) from None
    except RecursionError:
        raise Malformed(f"nested more than {MAX_DEPTH} levels deep") from None
    except Exception as error:  # noqa: BLE001 - the parser's own failures become user errors
        logger.debug("JSON parser failed", exc_info=True)
        raise Malformed(f"the parser failed ({type(error).__name__})") from None
    if not _depth_at_most(value, MAX_DEPTH):
        raise Malformed(f"nested more than {MAX_DEPTH} levels deep")
    return value
