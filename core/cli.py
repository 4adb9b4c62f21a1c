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

#: Examples at the end of each command's --help (commands that set their own epilog keep it).
EXAMPLES = {
    "run": ("dancebench run", "dancebench run --mocap my_dance.bvh --bpm 120 --offset 0.4",
            "dancebench run --backends mujoco --mode kinematic --out results/quick",
            "dancebench run --robot g1 --out results/g1"),
    "sweep": ("dancebench sweep --seeds 0-3 --backends mujoco,dart",
              "dancebench sweep --config my_sweep.toml --workers 2",
              "dancebench sweep --robot nao,op3,g1 --seeds 0-1"),
    "keyposes": ("dancebench keyposes", "dancebench keyposes --mocap my_dance.bvh --json t.json",
                 "dancebench keyposes --bpm-range 150-220 --compare-ik"),
    "video": ("dancebench video results/run-20261224-120000",),
    "sensitivity": ("dancebench sensitivity --backends mujoco,dart",),
    "rig": ("dancebench rig my_dance.bvh",),
    "backends": ("dancebench backends",),
    "export-robot": ("dancebench export-robot --format urdf --out nao.urdf",
                     "dancebench export-robot --format mjcf --out nao.xml",
                     "dancebench export-robot --robot op3 --format mjcf --out op3.xml"),
    "robots": ("dancebench robots", "dancebench robots --json"),
}  # fmt: skip


class _OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line like every other user error (and exit 2),
    and ``examples`` (command lines) end the help, as written."""

    examples: tuple[str, ...] = ()

    def format_help(self) -> str:
        text = super().format_help()
        if self.examples and not self.epilog:
            text += "\nexamples:\n" + "".join(f"  {line}\n" for line in self.examples)
        return text

    def error(self, message: str):
        command = self.prog.removeprefix("dancebench").strip()  # "" for the top level
        where = f"{command}: " if command else ""
        self.exit(2, f"dancebench: error: {where}{message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog="dancebench",
        description="Retarget human dance motion capture onto NAO (or OP3, G1) and measure it per "
        "engine.",
    )
    from dancebench.run.provenance import package_version

    version = package_version("dancebench") or "unknown"
    parser.add_argument("--version", action="version", version=f"dancebench {version}")
    subparsers = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_OneLineParser
    )
    for name in COMMAND_MODULES:
        importlib.import_module(f"dancebench.commands.{name}").register(subparsers)
    for name, sub in subparsers.choices.items():
        sub.examples = EXAMPLES.get(name, ())
    return parser


class _PipeGuard:
    """stdout that, once its reader has gone (``dancebench backends | head -1``), writes on
    into /dev/null: the command finishes its work (and its files) quietly instead of dying
    with "Broken pipe"."""

    def __init__(self, stream):
        self._stream = stream

    def _to_null(self) -> None:
        import os

        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, self._stream.fileno())
        os.close(null)

    def write(self, text):
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._to_null()
            return len(text)

    def flush(self):
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._to_null()

    def __getattr__(self, name):
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    if not (sys.argv[1:] if argv is None else argv):  # a bare `dancebench`: what it can do
        parser.print_help()
        return 0
    if not isinstance(sys.stdout, _PipeGuard) and hasattr(sys.stdout, "fileno"):
        try:
            sys.stdout.fileno()
            sys.stdout = _PipeGuard(sys.stdout)
        except (OSError, ValueError):  # captured (pytest, a notebook): nothing to guard
            pass
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except DanceBenchError as error:
        print(f"dancebench: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader of stdout went away (`| head`): not an error
        return 0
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
