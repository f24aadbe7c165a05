"""The ``fta`` command line: a thin layer over the Python API.

Every command prints a readable summary, or with ``--json`` one JSON object on stdout. Bad input
is one line on stderr and exit status 2; an interruption is status 130.
"""

from __future__ import annotations

import logging
import sys
import warnings
from collections.abc import Sequence

from fta.cli.output import emit
from fta.cli.parser import Command, build_parser, command_names
from fta.errors import FtaError, FtaWarning, OptionError

#: Exit status of bad input (argparse's own).
EXIT_USAGE = 2
#: Exit status of an interrupted run (128 + SIGINT).
EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 2 bad input, 130 interrupted).

    No Python warning or library log record reaches the terminal as it is: a run that succeeds
    turns the first into one ``fta: note:`` line on stderr; a failed run prints only its error
    line.
    """
    logged = _Records(logging.WARNING)  # a library's log records, which would print as they are
    root = logging.getLogger()
    root.addHandler(logged)
    try:
        with warnings.catch_warnings(record=True) as caught:  # the filters stay the process's
            status = _run(argv)
    finally:
        root.removeHandler(logged)
    notes = [_note(w) for w in caught] + [f"{r.name}: {r.getMessage()}" for r in logged.records]
    if notes and status == 0:
        more = f" (and {len(notes) - 1} more)" if len(notes) > 1 else ""
        sys.stderr.write(f"fta: note: {' '.join(notes[0].split())[:300]}{more}\n")
    return status


class _Records(logging.Handler):
    def __init__(self, level: int) -> None:
        super().__init__(level)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def _note(w: warnings.WarningMessage) -> str:
    """A warning as a note: fta's own as it is, any other (numpy, scipy) with where it arose,
    since it means a numerical step lost accuracy."""
    if issubclass(w.category, FtaWarning):
        return str(w.message)
    return (f"{w.category.__name__} in {w.filename.rsplit('/', 1)[-1]}:{w.lineno}: {w.message}; "
            "the result may be inaccurate")


def _run(argv: Sequence[str] | None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:  # help for the person, one line for the script
            parser.print_help()
            sys.stdout.flush()
            names = command_names()
            raise OptionError(f"no command given; commands are: {', '.join(names)}",
                              option="COMMAND", choices=names)
        run: Command = args.run
        return run(args) or 0
    except FtaError as exc:
        sys.stderr.write(f"fta: error: {exc}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write("fta: interrupted\n")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return 0


__all__ = ["build_parser", "command_names", "emit", "main"]
