"""Config parsing: the paper design loads, and every way a config can be wrong is one
clear message naming the key (and a CLI exit status of 2, never a traceback)."""

from __future__ import annotations

import copy

import pytest
from conftest import BASE, PAPER, ROOT, assert_cli_error, run_python

from generator.contract.errors import ConfigError
from generator.contract.spec import build_spec, load_spec


def test_paper_config():
    spec = load_spec(PAPER)
    assert spec.actor_hidden == (108,) and spec.critic_hidden == (108,)
    assert spec.action_size == 5 and spec.batch == 8
    assert (spec.numeric.int_bits, spec.numeric.frac_bits, spec.numeric.width) == (8, 24, 32)
    assert spec.numeric.rounding == "floor"
    assert spec.hardware.clock_mhz == 200.0
    assert spec.actor_sizes == (spec.state_size, 108, 5)
    assert spec.critic_sizes == (spec.state_size + 5, 108, 1)


def test_every_config_in_configs_dir_loads():
    for path in sorted((ROOT / "configs").glob("*.toml")):
        load_spec(path)


def test_hash_ignores_layout_but_not_content(tmp_path):
    a = load_spec(PAPER)
    text = PAPER.read_text()
    (tmp_path / "same.toml").write_text("# a comment\n" + text)
    assert load_spec(tmp_path / "same.toml").config_hash() == a.config_hash()
    (tmp_path / "other.toml").write_text(text.replace("batch = 8", "batch = 16"))
    assert load_spec(tmp_path / "other.toml").config_hash() != a.config_hash()


def _with(path: str, value):
    raw = copy.deepcopy(BASE)
    section, _, key = path.rpartition(".")
    table = raw[section] if section else raw
    if value is _DELETE:
        del table[key]
    else:
        table[key] = value
    return raw


_DELETE = object()

BAD = [
    ("unknown top key", _with("colour", "red"), "unknown key 'colour'"),
    ("unknown key", _with("network.hiden", [3]), "unknown key 'network.hiden'"),
    ("missing key", _with("network.batch", _DELETE), "missing required key 'network.batch'"),
    ("missing name", _with("name", _DELETE), "missing required key 'name'"),
    ("batch 0", _with("network.batch", 0), "'network.batch' must be a positive integer"),
    ("negative size", _with("network.state_size", -3), "'network.state_size' must be a positive"),
    ("zero hidden", _with("network.actor_hidden", [4, 0]), "'network.actor_hidden[1]'"),
    (
        "hidden not list",
        _with("network.critic_hidden", 4),
        "'network.critic_hidden' must be a list",
    ),
    ("bool size", _with("network.action_size", True), "'network.action_size' must be a positive"),
    ("string size", _with("network.batch", "8"), "'network.batch' must be a positive integer"),
    ("too wide", _with("numeric.frac_bits", 25), "= 33 bits; at most 32"),
    ("one int bit", {**_with("numeric.int_bits", 1)}, "'numeric.int_bits' = 1"),
    ("rounding", _with("numeric.rounding", "stochastic"), "allowed: floor, nearest"),
    ("tanh range", _with("numeric.tanh_range", 3.0), "'numeric.tanh_range' = 3 must be a power"),
    ("tanh segments", _with("numeric.tanh_segments", 100), "must be a power of two >= 1"),
    ("tanh coarse", _with("numeric.tanh_segments", 2), "must be a power of two >= 1"),
    (
        "tanh range too big",
        {
            **BASE,
            "numeric": {"int_bits": 8, "frac_bits": 24, "tanh_range": 256.0, "tanh_segments": 512},
        },
        "not representable",
    ),
    ("not a table", _with("network", 3), "'network' must be a table"),
    ("clock", _with("hardware", {"clock_mhz": -5}), "'hardware.clock_mhz' must be a positive"),
    ("hardware key", _with("hardware", {"clok_mhz": 100}), "unknown key 'hardware.clok_mhz'"),
]


@pytest.mark.parametrize("raw,message", [(r, m) for _, r, m in BAD], ids=[i for i, _, _ in BAD])
def test_bad_config_is_one_clear_error(raw, message):
    with pytest.raises(ConfigError) as err:
        build_spec(raw)
    assert message in str(err.value)


def test_accumulator_not_exact_in_64_bits():
    raw = copy.deepcopy(BASE)
    raw["numeric"] = {"int_bits": 31, "frac_bits": 1, "tanh_range": 2.0, "tanh_segments": 4}
    with pytest.raises(ConfigError, match="not exact in a 64-bit accumulator"):
        build_spec(raw)


def test_batch_too_large_for_the_fraction():
    raw = copy.deepcopy(BASE)
    raw["numeric"] = {"int_bits": 4, "frac_bits": 4, "tanh_range": 4.0, "tanh_segments": 8}
    raw["network"]["batch"] = 64
    with pytest.raises(ConfigError, match="1/batch rounds to zero"):
        build_spec(raw)


def test_missing_section():
    raw = copy.deepcopy(BASE)
    del raw["numeric"]
    with pytest.raises(ConfigError, match=r"missing required table \[numeric\]"):
        build_spec(raw)


def test_file_errors(tmp_path):
    with pytest.raises(ConfigError, match="config file not found"):
        load_spec(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="is a directory"):
        load_spec(tmp_path)
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00name")
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_spec(tmp_path / "bin.toml")
    (tmp_path / "bad.toml").write_text("name = 'x'\n[network\n")
    with pytest.raises(ConfigError, match="malformed TOML"):
        load_spec(tmp_path / "bad.toml")


@pytest.mark.parametrize(
    "content,message",
    [
        ("name = 'x'\n[network\n", "malformed TOML"),
        ("name = 'x'\n[network]\nbatch = 0\n[numeric]\n", "missing required key"),
    ],
)
def test_cli_reports_bad_config_with_status_2(tmp_path, content, message):
    path = tmp_path / "c.toml"
    path.write_text(content)
    proc = run_python("-m", "generator", "demo", str(path))
    assert_cli_error(proc, message)
