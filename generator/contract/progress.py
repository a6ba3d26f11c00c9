"""Long work and tool runs (Verilator, Yosys, gcc): say what starts, roughly how long it
takes, and a heartbeat while it runs, so a long build never looks hung (:func:`heartbeat`);
a failed run is one error line with the log's path and the tool's own first error lines
(:func:`tool_failure`)."""

from __future__ import annotations

import contextlib
import re
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

from .errors import ConfigError

HEARTBEAT_S = 30.0


def _minutes(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"


@contextlib.contextmanager
def heartbeat(what: str, expected: str = "", every: float = HEARTBEAT_S,
              stream: TextIO | None = None, short: str = "") -> Iterator[None]:
    """Print ``what ...`` (and ``expected``, e.g. "about 6 min on 2 cores") now, then
    ``... still <short> (N s)`` (``short`` defaults to ``what``) every ``every`` seconds until
    the block ends, then how long it took. Lines go to ``stream`` (default: stdout,
    flushed)."""
    out = stream or sys.stdout
    start = time.monotonic()
    print(f"{what} ..." + (f" ({expected})" if expected else ""), file=out, flush=True)
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(every):
            print(f"  ... still {short or what} ({_minutes(time.monotonic() - start)})",
                  file=out, flush=True)

    thread = threading.Thread(target=beat, name="heartbeat", daemon=True)
    thread.start()
    ok = False
    try:
        yield
        ok = True
    finally:
        stop.set()
        thread.join()
        if ok:
            print(f"  done in {_minutes(time.monotonic() - start)}", file=out, flush=True)


_ERROR_LINE = re.compile(r"%Error|\berror\b|syntax error|[Ee]rror:|ERROR")


def tool_failure(what: str, log: str | Path, lines: int = 8) -> ConfigError:
    """The ConfigError of a failed tool run: ``<what> failed; the whole log is <log>`` on the
    error line, the log's first error lines (else its last lines) below it."""
    path = Path(log)
    try:
        text = path.read_text(errors="replace").splitlines()
    except OSError:
        text = []
    errors = [t for t in text if _ERROR_LINE.search(t)]
    shown = (errors or text[-lines:])[:lines]
    return ConfigError(f"{what} failed; the whole log is {path}",
                       detail="\n".join(f"  {t}" for t in shown))
