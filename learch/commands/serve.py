"""``learch-nav serve``: the web app (DESIGN §6). Imports the app (and viser) only when run."""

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
                        help="address to bind (default 127.0.0.1: this machine only)")
    parser.add_argument("--port", type=int, default=None,
                        help="port; refused if in use (default 8080, or the next free one, "
                             "which is printed; 0: any)")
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
    from app.server import serve

    return serve(host=args.host, port=args.port, data=args.data, scenario=args.scenario,
                 learner=args.learner)
