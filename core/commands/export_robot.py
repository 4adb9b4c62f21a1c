"""``dancebench export-robot``: write a robot's model (NAO by default) as URDF or MJCF for
other tools."""

from __future__ import annotations

import argparse

from dancebench.commands.options import add_overwrite_option, add_robot_option


def register(subparsers) -> None:
    parser = subparsers.add_parser("export-robot", help="write a robot's model as URDF or MJCF")
    parser.add_argument("--format", choices=("urdf", "mjcf"), required=True)
    parser.add_argument("--out", required=True, metavar="PATH", help="file to write")
    add_overwrite_option(parser, "--out's model file")
    add_robot_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dancebench.commands.options import chosen_robot, writable_file
    from dancebench.common.atomic import write_output
    from dancebench.common.ownership import signed_xml

    # before the work: not a device, FIFO or symlink, nor a file dancebench may not replace
    out = writable_file("--out", args.out, args.overwrite)
    robot = chosen_robot(args)
    if args.format == "urdf":
        from dancebench.robots.urdf import urdf_string

        text = urdf_string(robot, sole_links=True)
    else:
        from dancebench import backends
        backends.backend_class("mujoco")  # the clear error if MuJoCo is missing
        from dancebench.backends.mujoco_ import mjcf_string

        text = mjcf_string(robot)
    write_output(out, signed_xml(text), option="--out", overwrite=args.overwrite)
    print(f"wrote the {args.format.upper()} model of {robot.title} to {args.out}")
    return 0
