"""The ``dancebench`` command line.

Every user error (a :class:`~core.errors.DanceBenchError`) becomes one line on stderr and exit
status 2, before anything is written.
"""

from __future__ import annotations

import argparse
import sys

from .errors import DanceBenchError


def _cmd_backends(args: argparse.Namespace) -> int:
    import backends

    for name, reason in backends.available().items():
        if reason is None:
            version = backends.backend_class(name).engine_version()
            print(f"{name:<9} {version:<10} available")
        else:
            print(
                f"{name:<9} {'-':<10} unavailable: {reason} "
                f"(pip install 'dancebench[{backends.extra(name)}]')"
            )
    return 0


def _cmd_export_robot(args: argparse.Namespace) -> int:
    from .atomic import write_text

    if args.format == "urdf":
        from robots.nao.urdf import urdf_string

        text = urdf_string(sole_links=True)
    else:
        import backends

        backends.backend_class("mujoco")  # the clear error if MuJoCo is missing
        from backends.mujoco_ import mjcf_string

        text = mjcf_string()
    write_text(args.out, text)
    print(f"wrote {args.format.upper()} model of NAO H25 V5 to {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dancebench",
        description="Retarget human dance motion capture onto NAO and measure it per engine.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("backends", help="list physics backends and whether they can load")
    p.set_defaults(func=_cmd_backends)

    p = sub.add_parser("export-robot", help="write the NAO model as URDF or MJCF")
    p.add_argument("--format", choices=("urdf", "mjcf"), required=True)
    p.add_argument("--out", required=True, metavar="PATH", help="file to write")
    p.set_defaults(func=_cmd_export_robot)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except DanceBenchError as error:
        print(f"dancebench: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
