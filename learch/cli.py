"""The ``learch-nav`` command line: one subcommand per module of :mod:`learch.commands`."""

from __future__ import annotations

import argparse
import importlib
import sys

from learch import __version__
from learch.commands import MODULES
from learch.core.errors import UserError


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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UserError as error:
        print(f"learch-nav: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("learch-nav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
