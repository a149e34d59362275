"""The ``learch-nav`` command line: one subcommand per module of :mod:`learch.commands`."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

from learch import __version__
from learch.commands import MODULES
from learch.core.errors import UserError
from learch.core.fileio import os_problem, shown_path


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line on stderr and exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse's signature
        self.exit(2, f"learch-nav: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="learch-nav",
        description="Multi-step LEARCH navigation: demonstrate, train, compare, correct.",
    )
    parser.add_argument("--version", action="version", version=f"learch-nav {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    subparsers.required = True
    for name in MODULES:
        importlib.import_module(f"learch.commands.{name}").register(subparsers)
    return parser


def _options(parser: argparse.ArgumentParser, command: str | None) -> dict[str, str]:
    """``dest`` -> how the command line spells it (``--out``; a positional: its metavar)."""
    found: dict[str, str] = {}
    for action in parser._actions:  # noqa: SLF001 - argparse keeps no public list
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:  # noqa: SLF001
            found.update(_options(action.choices[command], None))
        elif action.option_strings:
            found[action.dest] = max(action.option_strings, key=len)
        else:
            found[action.dest] = action.metavar or action.dest
    return found


def os_error_line(error: OSError, args: argparse.Namespace,
                  parser: argparse.ArgumentParser) -> str:
    """An :class:`OSError` that no command turned into a :class:`UserError`, as one line: the
    option whose path it concerns (the longest given path the file's name starts with), the
    file, the problem."""
    name = error.filename
    problem = os_problem(error)
    if name is None:
        return problem
    name = os.fsdecode(name)
    best, option = "", None
    for dest, value in vars(args).items():
        for given in value if isinstance(value, (list, tuple)) else [value]:
            if isinstance(given, (str, Path)) and str(given) and len(str(given)) > len(best) \
                    and name.startswith(str(Path(given).expanduser())):
                best, option = str(given), _options(parser, args.command).get(dest)
    return f"{option + ' ' if option else ''}{shown_path(name)}: {problem}"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UserError as error:
        print(f"learch-nav: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a name too long, a read-only or full disk, where no check was
        print(f"learch-nav: error: {os_error_line(error, args, parser)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("learch-nav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
