"""The one error type users see: a problem with their input, stated plainly; the one way a
command line reports it; the argument types every CLI shares."""

from __future__ import annotations

import argparse
import math
import sys
from typing import NoReturn


class ConfigError(ValueError):
    """Bad user input (config file, npz file, CLI argument, design folder, run directory).

    The message names the offending key or file and what is allowed; the CLIs
    print it and exit with status 2 instead of showing a traceback. ``detail`` (e.g. the
    first lines of a tool's log) is printed below the one ``error:`` line.
    """

    def __init__(self, message: str, detail: str = "") -> None:
        super().__init__(message)
        self.detail = detail


def one_line(text: str) -> str:
    """A message on one line: newlines and other control characters shown escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


class CliParser(argparse.ArgumentParser):
    """``argparse`` whose errors look like every other error of the project: the first line
    of stderr is ``error: ...``, then the usage; exit status 2."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {one_line(message)}\n")
        self.print_usage(sys.stderr)
        self.exit(2)


def _whole(text: str, least: int) -> int:
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or value < least:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= {least}")
    return value


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1 (counts: episodes, starts, jobs, pixels)."""
    return _whole(text, 1)


def seed_int(text: str) -> int:
    """An argparse type: a whole number >= 0 (random seeds)."""
    return _whole(text, 0)


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0 (timeouts)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number > 0")
    return value


def run_cli(parser: argparse.ArgumentParser, argv: list[str] | None) -> int:
    """Parse ``argv`` and run the chosen subcommand (``args.run``): a ConfigError becomes
    one ``error:`` line on stderr and exit status 2, never a traceback."""
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except ConfigError as err:
        print(f"error: {one_line(str(err))}", file=sys.stderr)
        if getattr(err, "detail", ""):
            print(err.detail.rstrip("\n"), file=sys.stderr)
        return 2
