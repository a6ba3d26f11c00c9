"""A compiled Verilator harness that streams jobs through a generated design.

``cosim/harness/stream_harness.cpp`` is compiled together with a design's RTL by
``verilator --cc --exe --build`` into one executable, which runs as a persistent
subprocess: job words go in on its stdin, output frames and measured cycle counts
come back on its stdout (the protocol is at the top of the C++ file). No Python runs
per simulated cycle, which makes it fast enough to be a training backend.

Builds are cached under ``build/rtl/harness/<digest>/``, keyed by the RTL sources,
the harness source, the compiler flags and the Verilator version; designs generated
from a spec go to ``build/rtl/designs/<name>-<hash of the generated text>/``. Both are
guarded by a file lock, so concurrent processes share one build.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import select
import struct
import subprocess
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from generator.contract.files import atomic_write_text
from generator.contract.layout import Job
from generator.contract.progress import heartbeat, tool_failure
from generator.contract.spec import DesignSpec
from generator.emit.verilog import render, write_design
from generator.hw import stream as protocol
from generator.hw.design import TOP, Design, elaborate
from generator.hw.manifest import load_design, manifest
from generator.hw.plan import Plan
from generator.hw.stream import STATUS_OK, JobResult, decode_result, encode_job, status_text

from .sim import VERILATOR_FLAGS, _verilator_root, rtl_sources, tool_env

# measured on 2 cores (docs/training.md): the paper design's harness, Verilator -O3 and C++ -O2
HARNESS_TIME = ("the first build of a design's harness takes a few minutes on 2 cores (about "
                "6 min for the paper design); later runs reuse it")

ROOT = Path(__file__).resolve().parent.parent
BUILD_ROOT = ROOT / "build" / "rtl"
HARNESS_SOURCE = Path(__file__).resolve().parent / "harness" / "stream_harness.cpp"
EXE = "stream_harness"
MAGIC, VERSION = 0x4E484350, 1  # "PCHN", protocol version

# Speed matters here (a job is ten thousand cycles or more): optimise the model fully.
# The model's C++ class is Vpechain_top whatever the design's top module is called (its
# module prefix), so one harness source serves every design.
VERILATOR_ARGS = (*VERILATOR_FLAGS, "--prefix", f"V{TOP}")
CXX_OPT = "-O2"


class HarnessError(RuntimeError):
    """The harness failed, died, broke the protocol or took too long."""


@contextlib.contextmanager
def _locked(root: Path) -> Iterator[None]:
    root.mkdir(parents=True, exist_ok=True)
    with open(root / ".lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def design_for(design: Design, root: Path = BUILD_ROOT) -> Path:
    """The generated design of ``spec`` (``rtl/``, ``files.f``, ``manifest.json``).

    The cache is keyed by the generated text, so a changed template or generator
    gives a fresh design rather than a stale one.
    """
    root = Path(root).resolve()
    files = render(design)
    h = hashlib.sha256(json.dumps(manifest(design, list(files)), sort_keys=True).encode())
    for name, text in files.items():
        h.update(name.encode())
        h.update(text.encode())
    out = root / "designs" / f"{design.spec.name}-{h.hexdigest()[:12]}"
    with _locked(root):
        if not (out / "manifest.json").is_file():
            tmp = Path(tempfile.mkdtemp(prefix=".gen-", dir=root))
            write_design(design, tmp)
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp.rename(out)
    return out


def _verilator_version() -> str:
    header = _verilator_root() / "include" / "verilated_config.h"
    return header.read_text() if header.is_file() else ""


def _make_env() -> dict[str, str]:
    return tool_env(f"CFG_CXXFLAGS_PCH_I=-include OPT_FAST={CXX_OPT} OPT_SLOW=-O1 "
                    f"OPT_GLOBAL={CXX_OPT}")


def build_harness(design_dir: str | Path, root: Path = BUILD_ROOT) -> Path:
    """The harness executable of a generated design, compiled unless already cached."""
    design, root = Path(design_dir).resolve(), Path(root).resolve()
    sources = rtl_sources(design)
    elaborated = load_design(design)
    words = elaborated.spec.hardware.stream_words
    args = (*VERILATOR_ARGS, "--top-module", elaborated.top)
    h = hashlib.sha256(f"{args}:{CXX_OPT}:{words}".encode())
    h.update(_verilator_version().encode())
    h.update(HARNESS_SOURCE.read_bytes())
    for src in sources:
        h.update(src.name.encode())
        h.update(src.read_bytes())
    digest = h.hexdigest()
    out = root / "harness" / digest[:16]
    exe, stamp = out / EXE, out / "pechain.stamp"
    with _locked(root):
        if stamp.is_file() and stamp.read_text() == digest and exe.is_file():
            return exe
        out.mkdir(parents=True, exist_ok=True)
        cmd = ["verilator", "--cc", "--exe", "--build", "-j", "2", *args,
               "-CFLAGS", f"{CXX_OPT} -DPECHAIN_WORDS={words}",
               "--Mdir", str(out / "obj"), "-o", str(exe),
               *[str(s) for s in sources], str(HARNESS_SOURCE)]
        log = out / "build.log"
        with heartbeat(f"building the Verilator harness of {design} in {out}", HARNESS_TIME,
                       short="building the harness"), log.open("w") as fh:
            proc = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, env=_make_env(),
                                  cwd=out)
        if proc.returncode != 0 or not exe.is_file():
            raise tool_failure(f"building the Verilator harness of {design}", log)
        atomic_write_text(stamp, digest)
    return exe


@dataclass(frozen=True)
class Frame:
    words: np.ndarray  # uint32, the whole output frame up to tlast
    job_cycles: int  # first input beat -> last output beat, inclusive, as measured
    sim_cycles: int  # cycles simulated since the harness started


class StreamHarness:
    """A running harness process; ``run`` puts one job's words through the design."""

    def __init__(self, exe: str | Path, plan: Plan, timeout: float = 120.0,
                 cycle_budget: int | None = None):
        self.plan = plan
        self.words_per_beat = plan.spec.hardware.stream_words
        self.timeout = timeout  # seconds to wait for any reply
        self.cycle_budget = (cycle_budget if cycle_budget is not None
                             else protocol.cycle_budget(plan, protocol.max_job_words(plan)))
        self.jobs = 0  # frames received
        self.sim_cycles = 0  # cycles simulated so far, as the harness last reported
        self._stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen([str(exe), str(self.cycle_budget)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self._stderr, bufsize=0)
        magic, version, words = struct.unpack("<3I", self._read(12))
        if magic != MAGIC or version != VERSION:
            self._fail(f"bad greeting (magic {magic:#x}, version {version})")
        if words != self.words_per_beat:
            self._fail(f"harness streams {words}-word beats, the design {self.words_per_beat}")

    # --- the pipe ---------------------------------------------------------------------

    def _stderr_tail(self) -> str:
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")[-2000:]

    def _fail(self, what: str) -> None:
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout=1)  # a harness that is exiting: wait for its status
        self.close(kill=True)
        tail = self._stderr_tail()
        code = self.proc.returncode
        raise HarnessError(f"RTL harness: {what} (exit status {code})"
                           + (f"\n{tail}" if tail else ""))

    def _read(self, n: int) -> bytes:
        fd = self.proc.stdout.fileno()
        chunks, got = [], 0
        deadline = time.monotonic() + self.timeout
        while got < n:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                self._fail(f"no reply within {self.timeout:g} s")
            chunk = os.read(fd, n - got)
            if not chunk:
                self._fail(f"output ended after {got} of {n} bytes")
            chunks.append(chunk)
            got += len(chunk)
        return b"".join(chunks)


    # --- jobs -------------------------------------------------------------------------

    def run(self, words: np.ndarray | list[int]) -> Frame:
        """Stream one input frame and return its output frame."""
        arr = np.asarray(words, dtype=np.uint32)
        if self.proc.poll() is not None:
            self._fail("the harness is not running")
        try:
            self.proc.stdin.write(struct.pack("<I", arr.size) + arr.astype("<u4").tobytes())
        except (BrokenPipeError, OSError) as err:
            self._fail(f"cannot send the job ({err})")
        (tag,) = struct.unpack("<I", self._read(4))
        if tag == 1:
            (length,) = struct.unpack("<I", self._read(4))
            self._fail(self._read(length).decode(errors="replace"))
        if tag != 0:
            self._fail(f"unknown record tag {tag}")
        count, job_cycles, sim_cycles = struct.unpack("<IQQ", self._read(20))
        out = np.frombuffer(self._read(4 * count), dtype="<u4").astype(np.uint32)
        self.jobs += 1
        self.sim_cycles = sim_cycles
        return Frame(out, job_cycles, sim_cycles)

    def run_job(self, job: Job, reuse_params: bool = False) -> tuple[JobResult, int]:
        """One job through the design: its decoded result and measured job cycles."""
        frame = self.run(encode_job(self.plan, job, reuse_params))
        try:
            result = decode_result(self.plan, frame.words)  # (numpy words: no list round trip)
        except ValueError as err:
            raise HarnessError(f"RTL harness: malformed output frame: {err}") from None
        status, cycles = int(result.status), int(result.compute_cycles)
        return JobResult(status, cycles, result.outputs), frame.job_cycles

    def outputs(self, job: Job, reuse_params: bool = False) -> dict[str, np.ndarray]:
        """The job's outputs, as :func:`generator.contract.golden.golden` returns them; a status
        other than ok is a :class:`HarnessError`."""
        result, _ = self.run_job(job, reuse_params)
        if result.status != STATUS_OK or result.outputs is None:
            raise HarnessError(f"the RTL reported status {result.status} "
                               f"({status_text(result.status)})")
        return result.outputs

    def close(self, kill: bool = False) -> None:
        if self.proc.poll() is None:
            if kill:
                self.proc.kill()
            else:
                with contextlib.suppress(OSError):
                    self.proc.stdin.write(struct.pack("<I", 0))
                    self.proc.stdin.close()
                try:
                    self.proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout=5)
        for stream in (self.proc.stdin, self.proc.stdout):
            with contextlib.suppress(OSError):
                stream.close()

    def __enter__(self) -> StreamHarness:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close(kill=True)


def open_harness(spec: DesignSpec, root: Path = BUILD_ROOT, timeout: float = 120.0
                 ) -> StreamHarness:
    """Generate ``spec``'s design (cached), build its harness (cached) and start it."""
    design = elaborate(spec)
    exe = build_harness(design_for(design, root), root)
    return StreamHarness(exe, design.plan, timeout)
