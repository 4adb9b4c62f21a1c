"""One module per ``dancebench`` subcommand; each defines ``register(subparsers)``.

A module's ``register`` adds its parser and sets ``func`` to a function taking the parsed
arguments and returning the exit status. User errors are raised as
:class:`~dancebench.common.errors.DanceBenchError`; :func:`dancebench.cli.main` prints them as one
line.
"""

# Order here is the order in `dancebench --help`.
COMMAND_MODULES = (
    "run", "sweep", "keyposes", "video", "check", "sensitivity", "rig", "clips", "backends",
    "export_robot", "robots",
)  # fmt: skip
