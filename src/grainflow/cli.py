"""The ``grainflow`` command: a thin layer over the public API.

Exit status: 0 success, 1 solver failure (one line on stderr), 2 bad input
(one line on stderr naming the flag and its allowed range), 130 interrupted.
No command prints a traceback: an unexpected exception is one line too (set
``GRAINFLOW_DEBUG=1`` to see the traceback).

Each command is a record in :data:`grainflow.commands.COMMANDS` (its flags, its run
function, what an interrupted run keeps); this module parses and reports.
"""

from __future__ import annotations

import argparse
import os
import sys

from .commands import COMMANDS, flag_of
from .commands.common import KEY_DEST, Parser
from .errors import InputError, SolverError, one_line


def _parser() -> argparse.ArgumentParser:
    """Return the parser of ``grainflow`` with a subparser per command of :data:`COMMANDS`."""
    from . import __version__

    p = Parser(prog="grainflow", description="Kinetic grain flow in a vertical channel (Haff's model).",
               epilog="Run 'grainflow COMMAND --help' for the options of a command.")
    p.add_argument("--version", action="version", version=f"grainflow {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", title="commands", parser_class=Parser)
    for command in COMMANDS.values():
        command.add_arguments(sub.add_parser(command.name, help=command.help, description=command.description))
    return p


def main(argv=None) -> int:
    """Run ``grainflow`` with the arguments ``argv`` (default: the command line) and return its exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:  # no command: the usage and the list of commands
        parser.print_help(sys.stderr)
        return 2
    command = COMMANDS[args.command]
    try:
        return command.run(args)
    except InputError as exc:
        print(f"grainflow {args.command}: error: {one_line(_input_error_message(command, args, exc))}",
              file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"grainflow {args.command}: solver failed: {one_line(str(exc))}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:
        print(f"grainflow {args.command}: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"grainflow {args.command}: error: out of memory (ask for fewer points or a smaller study)",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"grainflow {args.command}: interrupted{command.interrupt_hint}", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line for the user, the traceback on request
        if os.environ.get("GRAINFLOW_DEBUG"):
            raise
        print(f"grainflow {args.command}: internal error: {type(exc).__name__}: {one_line(str(exc), 300)} "
              "(please report it; GRAINFLOW_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


def _input_error_message(command, args, exc) -> str:
    """Return the message of ``exc`` with the parameter it names replaced by the flag the user typed."""
    msg = str(exc)
    flag = flag_of(exc.parameter)
    if command.names_case_flags:
        dest = KEY_DEST.get(exc.parameter)
        if dest is not None:  # name the flag the user typed, not the case key behind it
            if getattr(args, "si", False) and exc.parameter == "si.free_space":
                dest = "free_space"
            flag = flag_of(dest)
    if flag.startswith("--") and msg.startswith(exc.parameter + " "):
        msg = flag + msg[len(exc.parameter):]  # "--gamma must be ..."
    return msg


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
