"""``dancebench backends``: each physics backend, its engine version, and whether it loads."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "backends", help="list physics backends and whether they can load"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dancebench import backends
    for name, reason in backends.available().items():
        if reason is None:
            version = backends.backend_class(name).engine_version()
            print(f"{name:<9} {version:<10} available")
        else:
            fix = f"pip install 'dancebench[{backends.extra(name)}]'"
            print(f"{name:<9} {'-':<10} unavailable: {reason} (fix: {fix})")
    return 0
