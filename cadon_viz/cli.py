"""Command lines ``cadon-viz`` and ``cadon-label``: thin, one function per command.

Each command function lives in the ``commands`` module of its stage and keeps
heavy imports (torch, open3d, pybullet, viser) inside its body, so ``--help``
stays fast. :data:`COMMANDS` and :data:`LABEL_COMMANDS` are
:class:`cadon_viz.registry.LazyRegistry` tables of ``"module:function"`` names; a group
of commands (``cadon-viz eval ...``) is a table of its own.

Whatever a command raises that the user can fix (a :class:`cadon_viz.errors.UserError`,
an option out of range while the options are read, an operating-system error such as a
read-only folder) is printed as one ``ERROR <file or option>: <reason>`` line with exit
status 1; Ctrl+C prints one line with status 130.
"""

from __future__ import annotations

import os
import shlex
import sys
from collections.abc import Sequence
from typing import Any

import tyro

from cadon_viz.errors import UserError, os_error_message
from cadon_viz.registry import LazyRegistry

Commands = LazyRegistry[Any]

COMMANDS: Commands = Commands("command", {
    "demo": "cadon_viz.demo:demo",
    "check": "cadon_viz.data.commands:check",
    "reconstruct": "cadon_viz.recon.commands:reconstruct",
    "serve": "cadon_viz.viz.commands:serve",
    "generate": "cadon_viz.sim.commands:generate",
    "graph": "cadon_viz.graph.commands:graph",
    "benchmark": "cadon_viz.eval.commands:benchmark",
    "eval": Commands("command", {
        "correspondence": "cadon_viz.eval.commands:correspondence",
        "classify": "cadon_viz.eval.commands:classify",
        "tsne": "cadon_viz.eval.commands:tsne",
        "landing": "cadon_viz.eval.commands:landing",
        "pair": "cadon_viz.eval.commands:pair",
    }),
    "train": "cadon_viz.train.commands:train",
    "report": "cadon_viz.eval.commands:report",
    "ship": "cadon_viz.model.commands:ship",
    "import-bop": "cadon_viz.bop.commands:import_bop",
    "export-bop": "cadon_viz.bop.commands:export_bop",
})
"""``cadon-viz``'s commands: name -> ``"module:function"``, or a group's table."""

LABEL_COMMANDS: Commands = Commands("command", {
    "serve": "cadon_viz.label.commands:serve",
    "export": "cadon_viz.label.commands:export",
    "import": "cadon_viz.label.commands:import_",
    "stats": "cadon_viz.label.commands:stats",
})
"""``cadon-label``'s commands."""


_invocation: list[str] = []


def invocation() -> str:
    """The command line being run (``cadon-viz eval ...``), for results to record."""
    return shlex.join(_invocation)


def _run(table: Commands, prog: str, args: Sequence[str] | None) -> Any:
    args = list(sys.argv[1:] if args is None else args)
    groups = {k: table.peek(k) for k in table if isinstance(table.peek(k), LazyRegistry)}
    if args and args[0] in groups:
        return _run(groups[args[0]], f"{prog} {args[0]}", args[1:])
    if args and not args[0].startswith("-") and args[0] not in table:
        _unknown(prog, args[0], table)  # tyro prints the top-level help for NAME --help
    leaves = {k: table.get(k) for k in table if k not in groups}
    description = None
    if groups:
        description = "Command groups: " + ", ".join(
            f"{prog} {g} {{{','.join(sub)}}}" for g, sub in groups.items()
        )
    try:
        result = tyro.extras.subcommand_cli_from_dict(
            leaves, prog=prog, description=description, args=args
        )
    except UserError as e:
        _fail(str(e))
    except BrokenPipeError:  # the reader of stdout went away (`cadon-viz --help | head`)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(141)  # as a shell reports a process ended by SIGPIPE
    except OSError as e:
        _fail(os_error_message(e))
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        sys.exit(130)
    if isinstance(result, int):
        sys.exit(result)
    return result


def _unknown(prog: str, name: str, table: Commands) -> None:
    """Says that ``name`` is no command of ``prog`` (naming them) and exits with status 2."""
    print(f"ERROR {prog} {name}: unknown command; the commands are "
          f"{', '.join(table)} (see {prog} --help)", file=sys.stderr)
    sys.exit(2)


def _fail(message: str) -> None:
    print(f"ERROR {message}")
    sys.exit(1)


def main(args: Sequence[str] | None = None) -> Any:
    """Entry point of ``cadon-viz``."""
    _invocation[:] = ["cadon-viz", *(sys.argv[1:] if args is None else args)]
    return _run(COMMANDS, "cadon-viz", args)


def label_main(args: Sequence[str] | None = None) -> Any:
    """Entry point of ``cadon-label``."""
    _invocation[:] = ["cadon-label", *(sys.argv[1:] if args is None else args)]
    return _run(LABEL_COMMANDS, "cadon-label", args)


if __name__ == "__main__":
    # `python -m cadon_viz.cli` runs this file as __main__, a second copy of the module: the
    # command line must be kept in cadon_viz.cli, where the commands' invocation() reads it
    from cadon_viz import cli as _cli

    _cli.main()
