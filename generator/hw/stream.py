"""The host side of the stream protocol: a job -> input words, output words -> results.

The layout (documented in ``docs/architecture.md`` and each design's manifest) is
derived from the plan: 32-bit words, ``words_per_beat`` a beat; a header, the
parameters in key order unless reused, the minibatch; each section padded with
zero words to whole beats. Results: status code, compute cycles (padded to whole
beats), then the gradient stores and ``q`` in output-key order.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from generator.contract.layout import Job, output_shapes, param_shapes

from .plan import Plan

REUSE_PARAMS = 1  # header bit 0
STATUS_WORDS = 2  # the result stream opens with [status code, compute cycles]


class Status(enum.IntEnum):
    """The status code that opens every output frame: the RTL's localparams, the manifest's
    ``status_codes`` and the host's decoding all come from this table."""

    OK = 0
    SHORT = 1
    LONG = 2
    NO_PARAMS = 3
    BAD_HEADER = 4

    @property
    def text(self) -> str:
        return _STATUS_TEXT[self]


_STATUS_TEXT = {
    Status.OK: "ok",
    Status.SHORT: "stream ended (tlast) before the job was complete",
    Status.LONG: "no tlast on the job's last beat: the rest up to tlast is discarded",
    Status.NO_PARAMS: "reuse requested but no parameters loaded",
    Status.BAD_HEADER: "header has reserved bits set",
}
STATUS_OK, STATUS_SHORT, STATUS_LONG, STATUS_NO_PARAMS, STATUS_BAD_HEADER = Status
STATUS_NAMES = {s.value: s.text for s in Status}


def status_text(code: int) -> str:
    """What a status code means, also for codes no design sends."""
    return STATUS_NAMES.get(code, "unknown")


@dataclass(frozen=True)
class StreamLayout:
    """Beats of each section of a job at the configured stream width."""

    words_per_beat: int
    header_beats: int
    param_beats: int
    batch_beats: int
    status_beats: int
    result_beats: int

    @property
    def beat_bits(self) -> int:
        """Bits of a beat index within any section (the top's beat counter)."""
        longest = max(self.param_beats, self.batch_beats, self.status_beats, self.result_beats)
        return max(1, math.ceil(math.log2(longest))) if longest > 1 else 1


def stream_layout(plan: Plan) -> StreamLayout:
    p = plan.spec.hardware.stream_words
    return StreamLayout(
        words_per_beat=p,
        header_beats=1,
        param_beats=math.ceil(plan.param_words / p),
        batch_beats=math.ceil(plan.batch_words / p),
        status_beats=math.ceil(STATUS_WORDS / p),
        result_beats=math.ceil(plan.result_words / p),
    )


def param_offsets(plan: Plan) -> dict[str, int]:
    """Each parameter tensor's first word in the parameter section, in the order
    ``encode_job`` streams them (``param_shapes``: actor then critic, W before b)."""
    offsets, offset = {}, 0
    for key, shape in param_shapes(plan.spec).items():
        offsets[key] = offset
        offset += math.prod(shape)
    return offsets


def chain_starts_early(plan: Plan) -> bool:
    """Whether the PE chain starts in the cycle of the minibatch's last beat rather than in
    the cycle after it: when that beat holds only targets ``y`` (or padding), every word the
    passes read in their first stages is loaded by then, and ``y`` is first read by the
    critic error, stages later, once the beat is stored. The compute cycles (counted from
    the cycle after the last beat) are then one fewer."""
    lay = stream_layout(plan)
    sp = plan.spec
    before_y = sp.batch * (sp.state_size + sp.action_size)  # words of s and a
    if before_y > (lay.batch_beats - 1) * lay.words_per_beat:
        return False
    y_reads = [stage for p in plan.passes for po, pt in zip(p.post, p.timing.posts, strict=True)
               for buf, stage in zip(po.ins, pt.reads, strict=True) if buf == "y"]
    assert all(stage >= 1 for stage in y_reads), y_reads  # y is stored before it is read
    return True


def max_job_words(plan: Plan) -> int:
    """Input words of the longest job (parameters streamed), padding included."""
    return 1 + plan.param_words + plan.batch_words + plan.spec.hardware.stream_words * 3


def cycle_budget(plan: Plan, input_words: int) -> int:
    """Simulated cycles after which a simulation that has not seen its output frames gives
    up: every input and result word four times over at one a cycle, plus the compute."""
    return 4 * (input_words + plan.result_words) + 50_000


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
        for key in param_offsets(plan):  # the parameter section's order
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
