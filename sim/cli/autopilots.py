"""``flightsim autopilots list [--json]``: the autopilot plugins, built-in and installed.

A command-line module of its own so that building the ``flightsim`` parser does not import
:mod:`flightsim.autopilots.registry` (and python-control with it); the listing
imports it when it runs.
"""

from __future__ import annotations

import argparse
import json


def _cmd_list(args) -> int:
    # lazy: python-control; building the parser must not import it
    from flightsim.autopilots.registry import available

    infos = available()
    if args.json:
        print(json.dumps([i.to_dict() for i in infos], indent=2))
        return 0
    width = max(len(i.name) for i in infos)
    for i in infos:
        print(f"{i.name:{width}s}  {i.origin:12s}  {i.summary}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``autopilots list [--json]`` to a ``flightsim`` subparsers object."""
    p = subparsers.add_parser("autopilots", help="autopilot plugins (built-in and installed)")
    sub = p.add_subparsers(dest="autopilots_command", required=True)
    q = sub.add_parser("list", help="list built-in and installed autopilots")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=_cmd_list)
