"""``dancebench robots``: each humanoid, its size and where its description comes from."""

from __future__ import annotations

import argparse
import json


def register(subparsers) -> None:
    parser = subparsers.add_parser("robots", help="list the humanoids a dance can be danced by")
    parser.add_argument("--json", action="store_true",
                        help="one JSON object per line: name, dof, height_m, mass_kg, licence, "
                             "source")  # fmt: skip
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dancebench.robots.registry import ROBOT_NAMES, robot, summary

    for name in ROBOT_NAMES:
        row = summary(robot(name))
        if args.json:
            print(json.dumps(row))
        else:
            print(f"{row['name']:<5} {row['dof']:>3} dof  {row['height_m']:.3f} m  "
                  f"{row['mass_kg']:6.3f} kg  {row['licence']:<13} {row['source']}")  # fmt: skip
    return 0
