"""``learch-nav serve``: the web app (docs/design.md §6). Imports the app (and viser) only when run."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "serve",
        help="open the web app: demonstrate, train, compare, correct",
        description=(
            "Start the viser web app. On first start it saves a few expert demonstrations of "
            "the default scenario and trains N=1 and N=5 in the background, so that Compare "
            "shows a real comparison within a minute. Everything lives under --data."
        ),
    )
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (default 127.0.0.1: this machine only; beyond "
                             "loopback the app asks for the token printed in its address)")
    parser.add_argument("--port", type=int, default=None,
                        help="port; refused if in use (default 8080, or the next free one, "
                             "which is printed; 0: any)")
    token = parser.add_mutually_exclusive_group()
    token.add_argument("--token", dest="token", action="store_true", default=None,
                       help="ask every request for this launch's token (printed in the "
                            "address) on a loopback host too; beyond loopback it is asked "
                            "anyway")
    token.add_argument("--no-token", dest="token", action="store_false",
                       help="do not ask for a token beyond loopback (a warning says who can "
                            "then use the app)")
    parser.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                        help="a name this machine is reached by (a DNS entry, a proxy), "
                             "answered besides localhost, 127.0.0.1, ::1, --host, the "
                             "machine's own name and IP addresses; requests for any other "
                             "name are refused (DNS rebinding); may be repeated")
    parser.add_argument("--data", default=None, metavar="DIR",
                        help="data folder for demonstrations and models "
                             "(default: the user's data directory for learch-nav)")
    parser.add_argument("--scenario", default=None, metavar="NAME",
                        help="scenario opened first and seeded with expert demonstrations "
                             "(default: complex)")
    parser.add_argument("--learner", choices=("paper", "safe"), default="paper",
                        help="which models the app trains: paper (the paper's method, the "
                             "default) or safe (step-shared cost, route-aware goal and turn "
                             "features, acting under the safety shield: the configuration "
                             "chosen on validation data for collision-free navigation; its "
                             "models live apart, in models-safe)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from learch_app.server import serve

    return serve(host=args.host, port=args.port, data=args.data, scenario=args.scenario,
                 learner=args.learner, token=args.token, allow_hosts=tuple(args.allow_host))
