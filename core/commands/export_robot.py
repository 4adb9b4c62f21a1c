"""``dancebench export-robot``: write the NAO model as URDF or MJCF for other tools."""

from __future__ import annotations

import argparse

from dancebench.commands.options import add_overwrite_option


def register(subparsers) -> None:
    parser = subparsers.add_parser("export-robot", help="write the NAO model as URDF or MJCF")
    parser.add_argument("--format", choices=("urdf", "mjcf"), required=True)
    parser.add_argument("--out", required=True, metavar="PATH", help="file to write")
    add_overwrite_option(parser, "--out's model file")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dancebench.commands.options import writable_file
    from dancebench.common.atomic import write_output
    from dancebench.common.ownership import signed_xml

    # before the work: not a device, FIFO or symlink, nor a file dancebench may not replace
    out = writable_file("--out", args.out, args.overwrite)
    if args.format == "urdf":
        from dancebench.robots.nao.urdf import urdf_string

        text = urdf_string(sole_links=True)
    else:
        from dancebench import backends
        backends.backend_class("mujoco")  # the clear error if MuJoCo is missing
        from dancebench.backends.mujoco_ import mjcf_string

        text = mjcf_string()
    write_output(out, signed_xml(text), option="--out", overwrite=args.overwrite)
    print(f"wrote the {args.format.upper()} model of NAO H25 V5 to {args.out}")
    return 0
