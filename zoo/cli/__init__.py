"""The ``zoo`` command line: one module a command (``zoo/cli/<command>.py``), each with its
``add_parser`` and its ``run``.

Exit status: 0 on success, 2 for usage errors (bad recipe, unknown name, missing file), 1 for
failures while running. Errors are one line; ``zoo --debug ...`` shows the traceback.

Building the parser imports every command module, so none imports torch or Lightning at its
top: ``zoo --help``, ``zoo list`` and ``zoo runs`` answer without them (an import contract in
pyproject.toml holds them to it).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from zoo.allocator import keep_freed_memory
from zoo.errors import ZooError

log = logging.getLogger("zoo")

#: the commands in the order ``zoo --help`` lists them, and the module of each
COMMANDS = {
    "fit": "fit",
    "show": "show",
    "prepare": "prepare",
    "show-data": "show_data",
    "eval": "evaluate",
    "sweep": "sweep",
    "compare": "compare",
    "sample": "sample",
    "touches": "touches",
    "list": "list_components",
    "runs": "list_runs",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="zoo", description="Generative models for robot perception, composed by YAML recipes."
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS.values():
        importlib.import_module(f"zoo.cli.{module}").add_parser(sub)
    return parser


class _StderrHandler(logging.StreamHandler):
    """Writes to whatever ``sys.stderr`` is when a record is logged (a caller that swaps it,
    such as pytest's capture, gets the messages; a closed old stream is never written)."""

    @property
    def stream(self):  # type: ignore[override]
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``zoo *argv``; the exit status (``--help`` and argparse's usage errors return theirs
    instead of raising ``SystemExit``, so that a caller in Python gets a status either way)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return _status(exc)
    if not log.handlers:
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False
    keep_freed_memory()  # the process's tensors reuse freed memory (zoo.allocator)
    try:
        return importlib.import_module(f"zoo.cli.{COMMANDS[args.command]}").run(args) or 0
    except SystemExit as exc:  # a command's own parser: --help, or argparse's usage error
        return _status(exc)
    except ZooError as exc:
        if args.debug:
            raise
        print(f"zoo: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("zoo: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 -- one line unless --debug
        if args.debug:
            raise
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        print(
            f"zoo: error: {type(exc).__name__}: {message} (zoo --debug shows the traceback)",
            file=sys.stderr,
        )
        return 1


def _status(exc: SystemExit) -> int:
    """The exit status a ``SystemExit`` carries (a message instead of a number is a failure)."""
    return exc.code if isinstance(exc.code, int) else int(exc.code is not None)
