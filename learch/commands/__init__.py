"""Subcommands of the ``learch-nav`` CLI, one module each.

Each module defines ``register(subparsers)``, which adds its parser and sets ``func`` to a
function ``run(args) -> int``. Raise :class:`learch.core.errors.UserError` for user mistakes.
"""

MODULES = ("scenarios", "show", "demo", "train", "eval", "replay", "bench", "reproduce", "sweep",
           "teach", "serve", "export", "import")
