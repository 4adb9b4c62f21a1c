"""The ``dancebench`` command line.

Every user error (a :class:`~dancebench.common.errors.DanceBenchError`) becomes one line on stderr
and exit status 2, before anything is written. Subcommands live in :mod:`dancebench.commands`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .commands import COMMAND_MODULES
from .common.errors import DanceBenchError


class _OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line like every other user error (and exit 2)."""

    def error(self, message: str):
        self.exit(2, f"dancebench: error: {self.prog.removeprefix('dancebench ')}: {message} "
                     f"(see '{self.prog} --help')\n")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog="dancebench",
        description="Retarget human dance motion capture onto NAO and measure it per engine.",
    )
    from dancebench.run.provenance import package_version

    version = package_version("dancebench") or "unknown"
    parser.add_argument("--version", action="version", version=f"dancebench {version}")
    subparsers = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_OneLineParser
    )
    for name in COMMAND_MODULES:
        importlib.import_module(f"dancebench.commands.{name}").register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except DanceBenchError as error:
        print(f"dancebench: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a path that cannot be written after all (full disk, /sys, ...)
        where = f"{error.filename}: " if error.filename else ""
        print(f"dancebench: error: {where}{error.strerror or error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: whatever was being written has been removed
        print("dancebench: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED


#: 128 + SIGINT, as a shell reports Ctrl-C
EXIT_INTERRUPTED = 130


if __name__ == "__main__":
    sys.exit(main())
