"""Design config (TOML) -> validated, immutable :class:`DesignSpec`.

Every way a config can be wrong is caught here and reported as one
:class:`~generator.contract.errors.ConfigError` naming the key and what is allowed, so
nothing downstream (golden model, emitters, training) has to re-check.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .errors import ConfigError, one_line
from .files import NAME_RULE, is_name

ROUNDING_MODES = ("floor", "nearest")
MAX_WIDTH = 32  # raw values travel as int32 words in npz files and on the stream
ACC_LIMIT = 2**63 - 1  # dot products are accumulated exactly in a signed 64-bit register


@dataclass(frozen=True)
class NumericSpec:
    """The fixed-point format Q<int_bits>.<frac_bits> and how it rounds."""

    int_bits: int  # including the sign bit
    frac_bits: int
    rounding: str = "floor"
    tanh_range: float = 4.0  # R: the table covers [-R, R)
    tanh_segments: int = 256  # n equal segments

    @property
    def width(self) -> int:
        return self.int_bits + self.frac_bits

    @property
    def raw_min(self) -> int:
        return -(1 << (self.width - 1))

    @property
    def raw_max(self) -> int:
        return (1 << (self.width - 1)) - 1

    @property
    def one(self) -> int:
        """Raw value of 1.0."""
        return 1 << self.frac_bits

    @property
    def tanh_index_shift(self) -> int:
        """log2 of the segment width in raw LSBs: k = (z + R) >> shift."""
        return self.frac_bits - int(math.log2(self.tanh_segments / (2 * self.tanh_range)))

    @property
    def product_bound(self) -> int:
        """Largest magnitude of one rescaled product ``mul(a, b)``."""
        return (1 << max(2 * self.width - 2 - self.frac_bits, 0)) + 1

    def describe(self) -> str:
        return f"Q{self.int_bits}.{self.frac_bits} ({self.width}-bit, {self.rounding})"


STREAM_WORD_BITS = 32  # one raw value per 32-bit stream word, sign-extended
MAX_STREAM_BITS = 1024
MAX_PREFIX = 24  # characters of hardware.module_prefix


@dataclass(frozen=True)
class HardwareSpec:
    """Target-facing parameters of the generated accelerator."""

    clock_mhz: float = 200.0
    k: int = 4  # PE parallelism: stream elements handled per cycle, for every pass
    k_pass: tuple[tuple[str, int], ...] = ()  # per-pass overrides of k, sorted by pass name
    stream_bits: int = 32  # AXI4-Stream tdata width, a multiple of 32
    # k = "auto" is a request: generator.hw.design.elaborate chooses each pass's K within a
    # DSP budget (the elaborated spec has them in k_pass, k their largest); dsp_budget 0 =
    # the device's DSP count
    k_auto: bool = False
    dsp_budget: int = 0
    device: str = ""
    # prepended to the name of every generated module ("" = none), so two designs with
    # different prefixes elaborate together in one simulation or synthesis
    module_prefix: str = ""

    @property
    def stream_words(self) -> int:
        """Raw values per stream beat."""
        return self.stream_bits // STREAM_WORD_BITS

    def k_for(self, pass_name: str) -> int:
        return dict(self.k_pass).get(pass_name, self.k)


@dataclass(frozen=True)
class DesignSpec:
    """One accelerator design: the DDPG networks, the number format, the hardware."""

    name: str
    state_size: int
    action_size: int
    batch: int
    actor_hidden: tuple[int, ...]
    critic_hidden: tuple[int, ...]
    numeric: NumericSpec
    hardware: HardwareSpec = field(default_factory=HardwareSpec)

    def __post_init__(self) -> None:
        # the name becomes paths (hw_out/<name>, build caches), module and class names and
        # comments of every generated file: however a spec is made (a config, a manifest,
        # dataclasses.replace), it is identifier-like
        if not is_name(self.name):
            raise ConfigError(f"'name' = {self.name!r} is not a valid design name; allowed: "
                              f"{NAME_RULE}")

    @property
    def actor_sizes(self) -> tuple[int, ...]:
        """Layer widths from input to output: (S, h1, ..., A)."""
        return (self.state_size, *self.actor_hidden, self.action_size)

    @property
    def critic_sizes(self) -> tuple[int, ...]:
        """Layer widths from input to output: (S + A, h1, ..., 1)."""
        return (self.state_size + self.action_size, *self.critic_hidden, 1)

    @property
    def max_fan_in(self) -> int:
        """Longest exact sum the kernel forms (forward, backward or over the batch)."""
        sizes = [*self.actor_sizes, *self.critic_sizes, self.batch]
        return max(sizes)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["actor_hidden"] = list(self.actor_hidden)
        d["critic_hidden"] = list(self.critic_hidden)
        d["hardware"]["k_pass"] = dict(self.hardware.k_pass)
        hw = d["hardware"]
        for key in ("k_auto", "dsp_budget", "device"):
            del hw[key]
        if not self.hardware.module_prefix:  # (configs from before the prefix hash as then)
            del hw["module_prefix"]
        if self.hardware.k_auto:  # the config's form: the K are chosen again, identically
            hw["k"] = "auto"
            del hw["k_pass"]
            if self.hardware.dsp_budget:
                hw["dsp_budget"] = self.hardware.dsp_budget
            if self.hardware.device:
                hw["device"] = self.hardware.device
        return d

    def config_hash(self) -> str:
        """SHA-256 of the canonical spec: equal designs hash equal, whatever the TOML layout."""
        canonical = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canonical.encode()).hexdigest()


# --- schema -------------------------------------------------------------------------------

# section -> key -> (kind, default); default None means required.
_SCHEMA: dict[str, dict[str, tuple[str, Any]]] = {
    "": {"name": ("name", None)},
    "network": {
        "state_size": ("posint", None),
        "action_size": ("posint", None),
        "batch": ("posint", None),
        "actor_hidden": ("sizes", None),
        "critic_hidden": ("sizes", None),
    },
    "numeric": {
        "int_bits": ("posint", None),
        "frac_bits": ("posint", None),
        "rounding": ("str", "floor"),
        "tanh_range": ("number", 4.0),
        "tanh_segments": ("posint", 256),
    },
    "hardware": {
        "clock_mhz": ("number", 200.0),
        "k": ("k", 4),
        "k_pass": ("ktable", ()),
        "stream_bits": ("posint", 32),
        "dsp_budget": ("posint", 0),
        "device": ("str", ""),
        "module_prefix": ("prefix", ""),
    },
}
_REQUIRED_SECTIONS = ("network", "numeric")


def _where(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def _check_kind(section: str, key: str, kind: str, value: Any) -> Any:
    where = _where(section, key)
    is_int = isinstance(value, int) and not isinstance(value, bool)
    if kind == "str":
        if not isinstance(value, str) or not value:
            raise ConfigError(f"'{where}' must be a non-empty string, got {value!r}")
        return value
    if kind == "prefix":
        if not isinstance(value, str) or (value and not is_name(value)) or \
                len(value) > MAX_PREFIX:
            raise ConfigError(f"'{where}' = {value!r} is not a valid module prefix; allowed: "
                              f"\"\" (none) or a letter, then letters, digits or '_', at most "
                              f"{MAX_PREFIX} characters (e.g. \"paper_\")")
        return value
    if kind == "name":
        if not is_name(value):
            raise ConfigError(f"'{where}' = {value!r} is not a valid design name; allowed: "
                              f"{NAME_RULE}")
        return value
    if kind == "posint":
        if not is_int or value <= 0:
            raise ConfigError(f"'{where}' must be a positive integer, got {value!r}")
        return value
    if kind == "k":
        if value == "auto":
            return value
        if not is_int or value <= 0:
            raise ConfigError(
                f"'{where}' must be a positive integer or \"auto\", got {value!r}"
            )
        return value
    if kind == "number":
        if (not is_int and not isinstance(value, float)) or isinstance(value, bool):
            raise ConfigError(f"'{where}' must be a number, got {value!r}")
        if not math.isfinite(value) or value <= 0:
            raise ConfigError(f"'{where}' must be a positive finite number, got {value!r}")
        return float(value)
    if kind == "sizes":
        if not isinstance(value, list):
            raise ConfigError(f"'{where}' must be a list of positive integers, got {value!r}")
        for i, v in enumerate(value):
            if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
                raise ConfigError(
                    f"'{where}[{i}]' must be a positive integer (a hidden layer width), got {v!r}"
                )
        return tuple(value)
    if kind == "ktable":
        if not isinstance(value, dict):
            raise ConfigError(
                f"'{where}' must be a table of pass name = positive integer, got {value!r}"
            )
        for name, v in value.items():
            if not is_name(name):
                raise ConfigError(f"'{where}' has the key {name!r}, which is not a pass name "
                                  "(passes are named like critic_fwd1, actor_bwd2)")
            if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
                raise ConfigError(f"'{where}.{name}' must be a positive integer (a K), got {v!r}")
        return tuple(sorted(value.items()))
    raise AssertionError(kind)


def _read_section(raw: dict[str, Any], section: str) -> dict[str, Any]:
    table = raw if section == "" else raw.get(section, {})
    if not isinstance(table, dict):
        raise ConfigError(f"'{section}' must be a table ([{section}]), got {table!r}")
    schema = _SCHEMA[section]
    own_keys = set(schema) if section else set(schema) | set(_SCHEMA) - {""}
    unknown = sorted(set(table) - own_keys)
    if unknown:
        allowed = ", ".join(sorted(own_keys))
        raise ConfigError(
            f"unknown key '{one_line(_where(section, unknown[0]))}'; allowed here: {allowed}")
    out: dict[str, Any] = {}
    for key, (kind, default) in schema.items():
        if key not in table:
            if default is None:
                raise ConfigError(f"missing required key '{_where(section, key)}'")
            out[key] = default
            continue
        out[key] = _check_kind(section, key, kind, table[key])
    return out


def _is_power_of_two(x: float) -> bool:
    if x <= 0:
        return False
    m, _ = math.frexp(x)
    return m == 0.5


def _validate_numeric(n: NumericSpec, batch: int) -> None:
    if n.width > MAX_WIDTH:
        raise ConfigError(
            f"'numeric.int_bits' + 'numeric.frac_bits' = {n.width} bits; at most {MAX_WIDTH} "
            "bits are allowed"
        )
    if n.int_bits < 2:
        raise ConfigError(
            f"'numeric.int_bits' = {n.int_bits}: at least 2 (sign + one integer bit) are needed "
            "so that 1.0 (tanh's limit and its derivative's 'one') is representable"
        )
    if n.rounding not in ROUNDING_MODES:
        raise ConfigError(
            f"'numeric.rounding' = {n.rounding!r}; allowed: {', '.join(ROUNDING_MODES)}"
        )
    if not _is_power_of_two(n.tanh_range):
        raise ConfigError(
            f"'numeric.tanh_range' = {n.tanh_range:g} must be a power of two (e.g. 2, 4, 8)"
        )
    ratio = n.tanh_segments / (2 * n.tanh_range)
    if not _is_power_of_two(ratio) or ratio < 1:
        raise ConfigError(
            f"'numeric.tanh_segments' / (2 * 'numeric.tanh_range') = {ratio:g} must be a power "
            "of two >= 1 (segments at most 1.0 wide) so that segment indices and offsets are "
            "exact shifts"
        )
    if n.tanh_range > 2 ** (n.int_bits - 1):
        raise ConfigError(
            f"'numeric.tanh_range' = {n.tanh_range:g} is not representable with "
            f"int_bits = {n.int_bits}; at most {2 ** (n.int_bits - 1)}"
        )
    if n.tanh_index_shift < 0:
        raise ConfigError(
            f"tanh segments of width {2 * n.tanh_range / n.tanh_segments:g} are narrower than "
            f"one LSB of Q{n.int_bits}.{n.frac_bits}; use fewer 'numeric.tanh_segments'"
        )
    # The kernel's constant error scales must be representable and non-zero.
    if 2 / batch >= 2 ** (n.int_bits - 1):
        raise ConfigError(
            f"'network.batch' = {batch}: 2/batch is not representable with int_bits = "
            f"{n.int_bits}; use a larger batch or more integer bits"
        )
    if (1 / batch) * 2**n.frac_bits < 0.5:
        raise ConfigError(
            f"'network.batch' = {batch}: 1/batch rounds to zero with frac_bits = "
            f"{n.frac_bits}; at most {2 ** (n.frac_bits + 1)}"
        )


def _validate_hardware(hw: dict[str, Any], given: dict[str, Any]) -> None:
    # which devices exist is the hardware layer's knowledge (generator.hw.devices): a
    # device name is checked when the design is elaborated
    if hw["k"] == "auto":
        if "k_pass" in given:
            raise ConfigError(
                "'hardware.k_pass' cannot be combined with k = \"auto\" (auto chooses every "
                "pass's K); remove one of them"
            )
        if "dsp_budget" not in given and "device" not in given:
            raise ConfigError(
                "'hardware.k' = \"auto\" needs a DSP budget: set 'hardware.dsp_budget' "
                "(Stratix-V DSP blocks) or 'hardware.device' (a device name, e.g. "
                "stratix-v-5sgsd8)"
            )
    else:
        for key in ("dsp_budget", "device"):
            if key in given:
                raise ConfigError(
                    f"'hardware.{key}' is only used with k = \"auto\"; set k = \"auto\" or "
                    f"remove '{key}'"
                )
    bits = hw["stream_bits"]
    if bits % STREAM_WORD_BITS or not STREAM_WORD_BITS <= bits <= MAX_STREAM_BITS:
        raise ConfigError(
            f"'hardware.stream_bits' = {bits}; allowed: a multiple of {STREAM_WORD_BITS} from "
            f"{STREAM_WORD_BITS} to {MAX_STREAM_BITS}"
        )


def build_spec(raw: dict[str, Any], source: str = "config") -> DesignSpec:
    """Validate a parsed TOML document and build the immutable spec."""
    for section in _REQUIRED_SECTIONS:
        if section not in raw:
            raise ConfigError(f"{source}: missing required table [{section}]")
    try:
        top = _read_section(raw, "")
        net = _read_section(raw, "network")
        num = _read_section(raw, "numeric")
        hw = _read_section(raw, "hardware")
        given = raw.get("hardware", {})
        _validate_hardware(hw, given)
        auto = hw["k"] == "auto"
        if auto:
            hw["k"] = 1  # a request: generator.hw.design.elaborate chooses every pass's K
        hw["k_auto"] = auto
        numeric = NumericSpec(**num)
        _validate_numeric(numeric, net["batch"])
        spec = DesignSpec(
            name=top["name"],
            state_size=net["state_size"],
            action_size=net["action_size"],
            batch=net["batch"],
            actor_hidden=net["actor_hidden"],
            critic_hidden=net["critic_hidden"],
            numeric=numeric,
            hardware=HardwareSpec(**hw),
        )
        acc = spec.max_fan_in * numeric.product_bound + (1 << (numeric.width - 1))
        if acc > ACC_LIMIT:
            raise ConfigError(
                f"a dot product of {spec.max_fan_in} terms in Q{numeric.int_bits}."
                f"{numeric.frac_bits} can reach {acc:.3e}, which is not exact in a 64-bit "
                "accumulator; use more fractional bits, a narrower format or smaller layers"
            )
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    return spec


def spec_from_dict(d: dict[str, Any], source: str = "spec") -> DesignSpec:
    """The inverse of :meth:`DesignSpec.to_dict` (as stored in a design's manifest)."""
    try:
        raw = {
            "name": d["name"],
            "network": {k: d[k] for k in ("state_size", "action_size", "batch", "actor_hidden",
                                          "critic_hidden")},
            "numeric": d["numeric"],
            "hardware": d["hardware"],
        }
    except (KeyError, TypeError) as err:
        raise ConfigError(f"{source}: not a design spec (missing {err})") from None
    return build_spec(raw, source=source)


def load_spec(path: str | Path) -> DesignSpec:
    """Read and validate a TOML design config."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {p}") from None
    except IsADirectoryError:
        raise ConfigError(f"config path is a directory, not a TOML file: {p}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"cannot read config file {p}: it is not UTF-8 text ({err.reason} "
                          f"at byte {err.start}); a config is a TOML text file") from None
    except OSError as err:
        raise ConfigError(f"cannot read config file {p}: {err.strerror or err}") from None
    return spec_from_text(text, source=str(p))


def spec_from_text(text: str, source: str) -> DesignSpec:
    """A design config's TOML text (a file's, or one a run or checkpoint recorded),
    parsed and validated; ``source`` names it in the errors."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: malformed TOML: {err}") from None
    return build_spec(raw, source=source)
