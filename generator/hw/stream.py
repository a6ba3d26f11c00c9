"""The host side of the stream protocol: a job -> input words, output words -> results.

The layout (documented in ``docs/architecture.md`` and each design's manifest) is
derived from the plan: 32-bit words, ``words_per_beat`` a beat; a header, the
parameters in key order unless reused, the minibatch; each section padded with
zero words to whole beats. Results: status code, compute cycles (padded to whole
beats), then the gradient stores and ``q`` in output-key order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from generator.contract.golden import Job, output_shapes

from .cycles import STATUS_WORDS, stream_layout
from .plan import Plan

REUSE_PARAMS = 1  # header bit 0
STATUS_OK, STATUS_SHORT, STATUS_LONG, STATUS_NO_PARAMS, STATUS_BAD_HEADER = range(5)
STATUS_NAMES = {
    STATUS_OK: "ok",
    STATUS_SHORT: "stream ended before the job was complete",
    STATUS_LONG: "stream longer than the job",
    STATUS_NO_PARAMS: "reuse requested but no parameters loaded",
    STATUS_BAD_HEADER: "header has reserved bits set",
}


def _pad(words: list[int], per_beat: int) -> list[int]:
    return words + [0] * (math.ceil(len(words) / per_beat) * per_beat - len(words))


def _flat(arr: np.ndarray) -> list[int]:
    return (np.asarray(arr, dtype=np.int64).reshape(-1) & 0xFFFFFFFF).tolist()


def encode_job(plan: Plan, job: Job, reuse_params: bool = False) -> list[int]:
    """The job's input stream as unsigned 32-bit words, padded to whole beats."""
    p = plan.spec.hardware.stream_words
    arrays = job.to_arrays()
    words = _pad([REUSE_PARAMS if reuse_params else 0], p)
    if not reuse_params:
        params: list[int] = []
        for key in arrays:
            if key.startswith(("actor.", "critic.")):
                params += _flat(arrays[key])
        words += _pad(params, p)
    words += _pad(_flat(arrays["s"]) + _flat(arrays["a"]) + _flat(arrays["y"]), p)
    return words


@dataclass(frozen=True)
class JobResult:
    status: int
    compute_cycles: int  # as counted by the hardware
    outputs: dict[str, np.ndarray] | None  # None unless status == STATUS_OK


def _signed(words: list[int]) -> np.ndarray:
    arr = np.array(words, dtype=np.int64)
    return np.where(arr >= 1 << 31, arr - (1 << 32), arr)


def decode_result(plan: Plan, words: list[int]) -> JobResult:
    """Parse one output frame (all its words, padding included)."""
    lay = stream_layout(plan)
    head = lay.status_beats * lay.words_per_beat
    if len(words) < head:
        raise ValueError(f"output frame of {len(words)} words is shorter than its status")
    status, cycles = words[0], words[1] if STATUS_WORDS > 1 else 0
    if status != STATUS_OK:
        if len(words) != head:
            raise ValueError(f"error frame has {len(words)} words, expected {head}")
        return JobResult(status, cycles, None)
    expected = head + lay.result_beats * lay.words_per_beat
    if len(words) != expected:
        raise ValueError(f"result frame has {len(words)} words, expected {expected}")
    values = _signed(words[head : head + plan.result_words])
    shapes = output_shapes(plan.spec)
    outputs, offset = {}, 0
    for st in plan.stores:
        size = st.rows * st.cols
        outputs[st.key] = values[offset : offset + size].reshape(shapes[st.key])
        offset += size
    return JobResult(status, cycles, outputs)
