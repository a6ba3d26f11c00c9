"""The one error type users see: a problem with their input, stated plainly."""

from __future__ import annotations

import argparse
import sys


class ConfigError(ValueError):
    """Bad user input (config file, npz file, CLI argument).

    The message names the offending key or file and what is allowed; the CLIs
    print it and exit with status 2 instead of showing a traceback.
    """


def run_cli(parser: argparse.ArgumentParser, argv: list[str] | None) -> int:
    """Parse ``argv`` and run the chosen subcommand (``args.run``): a ConfigError becomes
    one ``error:`` line on stderr and exit status 2, never a traceback."""
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
