"""Bad input never costs a traceback, a file or a run.

Every case runs one command line (in this process, through the CLI's ``main``, unless it
must be a subprocess) in a scratch copy of a small world -- configs, job files, a generated
design, a trained run, checkpoints -- and asserts: exit status 2, the first line of stderr is
the expected ``error: ...``, no traceback, and no file of the world changed, appeared or
disappeared. The cases are grouped by class (the ``CLASS`` of each list); the positive tests
at the end check what the hardening must not break (stale files removed, a lowercase task,
a recreated checkpoints/ folder, the lock released, the host firmware build).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import tomllib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

import arm
import arm.render
import arm.scripted
import bench.run
import cosim.cli
import ddpg.cli
import generator.cli
from ddpg.nets import init_net
from ddpg.state import load_state, save_state
from generator.contract.errors import ConfigError
from generator.contract.files import comment_text, exclusive_lock
from generator.contract.npzio import META_KEYS, load_job, save_job
from generator.contract.random_jobs import make_job
from generator.contract.spec import build_spec, load_spec

CONFIGS = ROOT / "configs"
TRAIN = ["--quiet", "--episodes", "2", "--design", "cfg/paper.toml", "--set", "warmup_steps=20",
         "--set", "demo_episodes=0", "--set", "checkpoint_every=1", "--set", "buffer_size=1000"]
MAINS: dict[str, Callable[[list[str]], int]] = {
    "generator": generator.cli.main, "cosim": cosim.cli.main, "ddpg": ddpg.cli.main,
    "arm.scripted": arm.scripted.main, "arm.render": arm.render.main, "bench": bench.run.main,
}


# --- the world every case runs in ---------------------------------------------------------

def _toml(doc: dict) -> str:
    """A TOML document of tables of scalars and lists (enough for a design config)."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)  # a TOML basic string
        if isinstance(v, float) and not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = [f"{json.dumps(k)} = {value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for section, table in doc.items():
        if isinstance(table, dict):
            lines.append(f"[{section}]")
            for k, v in table.items():
                if isinstance(v, dict):
                    lines.append(f"{json.dumps(k)} = {{ " + ", ".join(
                        f"{json.dumps(a)} = {value(b)}" for a, b in v.items()) + " }")
                else:
                    lines.append(f"{json.dumps(k)} = {value(v)}")
    return "\n".join(lines) + "\n"


TINY = tomllib.loads((CONFIGS / "tiny.toml").read_text())


def tiny(**changes) -> str:
    """The tiny config with ``section.key`` (or ``name``) changed, as TOML."""
    doc = copy.deepcopy(TINY)
    for key, v in changes.items():
        section, _, name = key.rpartition(".")
        (doc.setdefault(section, {}) if section else doc)[name] = v
    return _toml(doc)


def _checkpoint(path: Path, design: str = "paper", actor=None, **state) -> Path:
    text = (CONFIGS / f"{design}.toml").read_text()
    spec = build_spec(tomllib.loads(text))
    if actor is None:
        actor = init_net(spec.actor_sizes, np.random.default_rng(0), out_scale=0.5)
    save_state(path, {"actor": actor, "episode": 2, "design_toml": text, "task": "A",
                      "backend": "fixed", **state})
    return path


@pytest.fixture(scope="module")
def assets(tmp_path_factory) -> Path:
    """Built once: configs, job files, a generated tiny design, a trained run, checkpoints."""
    w = tmp_path_factory.mktemp("assets")
    (w / "cfg").mkdir()
    for name in ("tiny", "paper", "nearest"):
        shutil.copy(CONFIGS / f"{name}.toml", w / "cfg")
    (w / "cfg" / "tiny_nearest.toml").write_text(tiny(**{"numeric.rounding": "nearest",
                                                          "name": "tiny_nearest"}))
    for name in ("tiny", "paper", "tiny_nearest"):
        spec = load_spec(w / "cfg" / f"{name}.toml")
        save_job(w / f"{name}.in.npz", make_job(spec, 1), spec)
    spec = load_spec(w / "cfg" / "tiny.toml")
    job = make_job(spec, 1)
    plain = {k: v.astype(np.int32) for k, v in job.to_arrays().items()}
    np.savez(w / "plain.in.npz", **plain)  # no record of its design
    cwd = Path.cwd()
    os.chdir(w)
    try:
        assert generator.cli.main(["generate", "cfg/tiny.toml", "--out", "design",
                                   "--backend", "verilog"]) == 0
        assert ddpg.cli.main(["train", "--run-dir", "run", *TRAIN]) == 0
    finally:
        os.chdir(cwd)
    _checkpoint(w / "ckpt.npz")
    return w


def _tree(root: Path) -> dict[str, str]:
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if p.is_symlink() or not p.is_dir():
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "?"
        else:
            out[rel + "/"] = "dir"
    return out


@pytest.fixture
def world(assets, tmp_path, monkeypatch) -> Path:
    w = tmp_path / "w"
    shutil.copytree(assets, w)
    monkeypatch.chdir(w)
    monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "egl"))
    return w


def run_main(prog: str, argv: list[str], capsys) -> tuple[int, str, str]:
    capsys.readouterr()
    try:
        code = MAINS[prog](argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def expect_error(world: Path, prog: str, argv: list[str], message: str, capsys,
                 allowed: tuple[str, ...] = ()) -> str:
    """Run one bad command line: exit 2, ``error: ...message...`` as the first line of
    stderr, no traceback, no file of the world changed (but those in ``allowed``)."""
    before = _tree(world)
    code, _, err = run_main(prog, argv, capsys)
    first = err.splitlines()[0] if err else ""
    assert code == 2, err[-3000:]
    assert first.startswith("error: "), err[-3000:]
    assert message in first, err[-3000:]
    assert "Traceback" not in err
    after = _tree(world)
    changed = sorted(k for k in set(before) | set(after)
                     if before.get(k) != after.get(k) and not k.startswith(allowed))
    assert not changed, changed
    return err


# --- 1. names that reach generated text or paths --------------------------------------------

BAD_NAMES = ["../../x", "a/b", "x\nmodule injected; endmodule", "", "1abc", "a-b", "a" * 65,
             "ab cd", "na\u00efve", ".hidden", "x*/", "x//y"]


@pytest.mark.parametrize("name", BAD_NAMES, ids=repr)
@pytest.mark.parametrize("command", ["generate", "generate-out", "inputs", "cosim-demo"])
def test_name_is_an_identifier(world, capsys, name, command):
    (world / "bad.toml").write_text(tiny(name=name))
    argv = {"generate": ("generator", ["generate", "bad.toml"]),
            "generate-out": ("generator", ["generate", "bad.toml", "--out", "o"]),
            "inputs": ("generator", ["inputs", "bad.toml", "--out", "o.npz"]),
            "cosim-demo": ("cosim", ["demo", "bad.toml"])}[command]
    expect_error(world, *argv, "is not a valid design name", capsys)
    assert not (world / "hw_out").exists() and not (world.parent / "x").exists()


@pytest.mark.parametrize("name", ["../../x", "x\nmodule injected; endmodule"], ids=repr)
def test_name_in_a_manifest_is_checked(world, capsys, name):
    man = world / "design" / "manifest.json"
    doc = json.loads(man.read_text())
    doc["spec"]["name"] = name
    man.write_text(json.dumps(doc))
    expect_error(world, "cosim", ["run", "design", "--inputs", "tiny.in.npz", "--out", "o.npz"],
                 "is not a valid design name", capsys)


def test_name_in_a_checkpoint_is_checked(world, capsys):
    st = load_state(world / "ckpt.npz")
    st["design_toml"] = st["design_toml"].replace('name = "paper"', 'name = "../../evil"')
    save_state(world / "ckpt.npz", st)
    expect_error(world, "ddpg", ["export", "ckpt.npz", "--out", "fw"],
                 "is not a valid design name", capsys)


def test_no_spec_can_carry_a_bad_name():
    spec = load_spec(CONFIGS / "tiny.toml")
    with pytest.raises(ConfigError, match="not a valid design name"):
        dataclasses.replace(spec, name="../x")  # the harness cache and bench make names so


@pytest.mark.parametrize("key", ["critic_fwd1\nmodule x;", "../p", "no_such_pass"], ids=repr)
@pytest.mark.parametrize("command", ["inputs", "golden", "generate"])
def test_k_pass_keys_inputs_golden_and_generate_agree(world, capsys, key, command):
    (world / "bad.toml").write_text(tiny(**{"hardware.k_pass": {key: 1}}))
    argv = {"inputs": ["inputs", "bad.toml", "--out", "o.npz"],
            "golden": ["golden", "bad.toml", "--inputs", "tiny.in.npz", "--out", "o.npz"],
            "generate": ["generate", "bad.toml", "--out", "o"]}[command]
    message = "no such pass in this design" if key == "no_such_pass" else "is not a pass name"
    expect_error(world, "generator", argv, message, capsys)


@pytest.mark.parametrize("device", ["xc7\nmodule x;", "nosuchpart"], ids=repr)
def test_device_is_checked_everywhere(world, capsys, device):
    (world / "bad.toml").write_text(tiny(**{"hardware.k": "auto", "hardware.device": device}))
    expect_error(world, "generator", ["inputs", "bad.toml", "--out", "o.npz"],
                 "is not a known device", capsys)


def test_checkpoint_name_cannot_break_the_c_comment(world, capsys):
    odd = world / "ep*\n #error injected\n.npz"
    shutil.copy(world / "ckpt.npz", odd)
    code, _, err = run_main("ddpg", ["export", str(odd), "--out", "fw"], capsys)
    assert code == 0, err
    header = (world / "fw" / "policy.c").read_text().split("*/", 1)[0]
    assert "#error" in header and "\n #error" not in header  # kept, on the comment's line
    assert comment_text("a*/b\n/*c") == "a*_/b?/_*c"


# --- 2. damaged files: a clear error, never a traceback -------------------------------------

def _npy(p: Path) -> None:
    with p.open("wb") as f:
        np.save(f, np.zeros(3))


def _pickled(p: Path) -> None:
    np.savez(p, x=np.array([{"a": 1}], dtype=object))


def _truncate(p: Path) -> None:
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])


NPZ_DAMAGE: dict[str, tuple[Callable[[Path], None], str]] = {
    "empty": (lambda p: p.write_bytes(b""), "the file is empty"),
    "text": (lambda p: p.write_text("hello\n"), "it is not an npz archive"),
    "npy": (_npy, "it is a single .npy array"),
    "truncated": (_truncate, "truncated or damaged"),
    "pickled": (_pickled, "pickled data"),
    "directory": (lambda p: (p.unlink(), p.mkdir()), "it is a directory"),
    "missing": (lambda p: p.unlink(), "not found"),
}


@pytest.mark.parametrize("damage", list(NPZ_DAMAGE))
def test_damaged_job_file(world, capsys, damage):
    fn, message = NPZ_DAMAGE[damage]
    fn(world / "tiny.in.npz")
    expect_error(world, "generator", ["golden", "cfg/tiny.toml", "--inputs", "tiny.in.npz",
                                      "--out", "o.npz"], message, capsys)


@pytest.mark.parametrize("damage", list(NPZ_DAMAGE))
def test_damaged_checkpoint_to_export(world, capsys, damage):
    fn, message = NPZ_DAMAGE[damage]
    fn(world / "ckpt.npz")
    expect_error(world, "ddpg", ["export", "ckpt.npz", "--out", "fw"], message, capsys)


@pytest.mark.parametrize("damage", ["empty", "text", "npy", "truncated", "pickled"])
def test_damaged_resume_state(world, capsys, damage):
    NPZ_DAMAGE[damage][0](world / "run" / "state.npz")
    expect_error(world, "ddpg", ["train", "--run-dir", "run", *TRAIN],
                 NPZ_DAMAGE[damage][1], capsys)


@pytest.mark.parametrize("change,message", [
    (lambda st: st.pop("agent"), "is damaged or from another design"),
    (lambda st: st.update(episode="x"), "is damaged or from another design"),
    (lambda st: st["agent"]["actor"].pop(), "do not have this design's shapes"),
    (lambda st: st.update(noise_rng="{"), "is damaged or from another design"),
    (lambda st: st.update(episode=5), "has already trained 5 episodes"),
], ids=["no-agent", "episode-text", "short-actor", "rng-text", "more-episodes"])
def test_resume_state_with_wrong_entries(world, capsys, change, message):
    st = load_state(world / "run" / "state.npz")
    change(st)
    save_state(world / "run" / "state.npz", st)
    expect_error(world, "ddpg", ["train", "--run-dir", "run", *TRAIN], message, capsys)


def test_state_without_structure(world, capsys):
    np.savez(world / "run" / "state.npz", x=np.zeros(2))
    expect_error(world, "ddpg", ["train", "--run-dir", "run", *TRAIN], "no '__structure__'",
                 capsys)


@pytest.mark.parametrize("text,message", [
    ("", "train.json is damaged"),
    ("{\"config\": {", "train.json is damaged"),
    ("[1, 2]", "train.json is damaged"),
    ("{\"config\": 3, \"design_toml\": \"\"}", "train.json is damaged"),
    ("\xff\xfe", "train.json is damaged"),
], ids=["empty", "truncated", "list", "wrong-keys", "binary"])
def test_damaged_train_json(world, capsys, text, message):
    (world / "run" / "train.json").write_bytes(text.encode("latin-1"))
    expect_error(world, "ddpg", ["train", "--run-dir", "run", *TRAIN], message, capsys)


@pytest.mark.parametrize("edit,message", [
    (lambda rows: ["garbage", *rows[1:]], "line 1 is not a metrics row"),
    (lambda rows: [rows[0], "{\"no_episode\": 1}"], "line 2 is not a metrics row"),
    (lambda rows: [rows[1], rows[0]], "expected 0 (rows out of order"),
    (lambda rows: [rows[0], rows[0], rows[1]], "expected 1 (rows out of order"),
    (lambda rows: rows[:1], "holds 1 of the 2 episodes"),
    (lambda rows: [], "holds 0 of the 2 episodes"),
], ids=["garbage-line", "wrong-keys", "out-of-order", "duplicated", "truncated", "empty"])
def test_damaged_metrics(world, capsys, edit, message):
    path = world / "run" / "metrics.jsonl"
    rows = path.read_text().splitlines()
    path.write_text("".join(r + "\n" for r in edit(rows)))
    expect_error(world, "ddpg", ["train", "--run-dir", "run", *TRAIN], message, capsys)


def test_metrics_missing(world, capsys):
    (world / "run" / "metrics.jsonl").unlink()
    expect_error(world, "ddpg", ["train", "--run-dir", "run", *TRAIN], "metrics.jsonl is missing",
                 capsys)


def test_state_without_train_json(world, capsys):
    (world / "run" / "train.json").unlink()
    expect_error(world, "ddpg", ["train", "--run-dir", "run", *TRAIN],
                 "holds state.npz but no train.json", capsys)


@pytest.mark.parametrize("doc,message", [
    ({"config_hash": "x"}, "has no design spec"),
    ({"spec": [1]}, "has no design spec"),
    ({"spec": {"name": "tiny"}}, "not a design spec"),
    ("not json", "cannot read"),
    (None, "is not a generated design"),
], ids=["no-spec", "spec-list", "spec-partial", "text", "missing"])
@pytest.mark.parametrize("command", ["run", "timeline", "synth"])
def test_damaged_manifest(world, capsys, doc, message, command):
    man = world / "design" / "manifest.json"
    if doc is None:
        man.unlink()
    else:
        man.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    argv = {"run": ("cosim", ["run", "design", "--inputs", "tiny.in.npz", "--out", "o.npz"]),
            "timeline": ("cosim", ["timeline", "design"]),
            "synth": ("generator", ["synth", "design"])}[command]
    expect_error(world, *argv, message, capsys)


@pytest.mark.parametrize("edit,message", [
    (lambda d: (d / "rtl" / "fx_mul.sv").unlink(), "fx_mul.sv is missing"),
    (lambda d: (d / "rtl" / "files.f").write_text("../../etc/passwd\n"),
     "which is not an RTL file"),
    (lambda d: (d / "rtl" / "files.f").write_text(""), "lists no RTL files"),
    (lambda d: (d / "rtl" / "files.f").unlink(), "is not a generated design"),
], ids=["missing-sv", "files-f-escapes", "files-f-empty", "no-files-f"])
@pytest.mark.parametrize("command", ["run", "synth"])
def test_damaged_design_folder(world, capsys, edit, message, command):
    edit(world / "design")
    argv = {"run": ("cosim", ["run", "design", "--inputs", "tiny.in.npz", "--out", "o.npz"]),
            "synth": ("generator", ["synth", "design"])}[command]
    expect_error(world, *argv, message, capsys)


@pytest.mark.parametrize("content,message", [
    (b"\xff\xfe\x00\x01binary", "it is not UTF-8 text"),
    (b"name = 'a'\x00", "malformed TOML"),
    (b"[network\n", "malformed TOML"),
], ids=["binary", "nul", "malformed"])
@pytest.mark.parametrize("command", ["train", "inputs"])
def test_binary_or_malformed_design(world, capsys, content, message, command):
    (world / "bin.toml").write_bytes(content)
    argv = {"train": ("ddpg", ["train", "--quiet", "--run-dir", "r", "--design", "bin.toml"]),
            "inputs": ("generator", ["inputs", "bin.toml", "--out", "o.npz"])}[command]
    expect_error(world, *argv, message, capsys)


# --- 3. bad values: refused, never accepted silently ---------------------------------------

BAD_SETTINGS = ["critic_lr=nan", "actor_lr=-1e-3", "actor_lr=0", "critic_lr=inf", "gamma=1",
                "gamma=nan", "tau=0", "tau=1.5", "guide_start=2", "noise_end=-0.1",
                "buffer_size=0", "checkpoint_every=0", "max_grad_norm=-1", "max_grad_norm=nan",
                "seed=-1", "warmup_steps=-5", "demo_episodes=-1", "guide_end=nan"]


@pytest.mark.parametrize("setting", BAD_SETTINGS)
def test_bad_training_setting(world, capsys, setting):
    name = setting.split("=")[0]
    expect_error(world, "ddpg", ["train", "--quiet", "--run-dir", "r", "--set", setting],
                 f"'{name}' must be", capsys)
    assert not (world / "r").exists()


@pytest.mark.parametrize("setting,message", [
    ("binary_magnet=maybe", "is not a valid binary_magnet (true or false)"),
    ("episodes=1.5", "is not a valid episodes (a whole number)"),
    ("colour=red", "expected NAME=VALUE"),
    ("actor_lr", "expected NAME=VALUE"),
    ("task=z", "unknown task 'Z'"),
    ("backend=gpu", "unknown backend 'gpu'"),
    ("distribution=huge", "unknown distribution 'huge'"),
])
def test_bad_set_syntax(world, capsys, setting, message):
    expect_error(world, "ddpg", ["train", "--quiet", "--run-dir", "r", "--set", setting],
                 message, capsys)


def _bad_actor(kind: str):
    spec = load_spec(CONFIGS / "paper.toml")
    actor = init_net(spec.actor_sizes, np.random.default_rng(0), out_scale=0.5)
    if kind == "nan":
        actor[0][0][3, 4] = np.nan
    elif kind == "inf":
        actor[1][1][0] = -np.inf
    elif kind == "shape":
        actor[0] = (actor[0][0][:, :-1], actor[0][1])
    elif kind == "layers":
        actor = actor[:1]
    elif kind == "text":
        actor[0] = (np.array(["a"] * 3), actor[0][1])
    return actor


@pytest.mark.parametrize("kind,message", [
    ("nan", "not finite (NaN or infinity)"), ("inf", "not finite (NaN or infinity)"),
    ("shape", "needs (108, 23)"), ("layers", "the actor has 1 layers"),
    ("text", "not real numbers"),
])
@pytest.mark.parametrize("command", ["export", "evaluate"])
def test_bad_checkpoint_weights(world, capsys, kind, message, command):
    if command == "export":
        _checkpoint(world / "ckpt.npz", actor=_bad_actor(kind))
        argv = ["export", "ckpt.npz", "--out", "fw"]
    else:
        _checkpoint(world / "run" / "checkpoints" / "ep00001.npz", actor=_bad_actor(kind))
        argv = ["evaluate", "run"]  # (checkpoints are checked before any is evaluated)
    expect_error(world, "ddpg", argv, message, capsys)


@pytest.mark.parametrize("entries,message", [
    ({"task": "Q"}, "the task is 'Q'"), ({"episode": -1}, "the episode is -1"),
    ({"backend": "gpu"}, "the backend is 'gpu'"), ({"design_toml": "[x"}, "malformed TOML"),
])
def test_bad_checkpoint_entries(world, capsys, entries, message):
    _checkpoint(world / "ckpt.npz", **entries)
    expect_error(world, "ddpg", ["export", "ckpt.npz", "--out", "fw"], message, capsys)


def test_resume_with_fewer_episodes(world, capsys):
    argv = ["train", "--run-dir", "run", *TRAIN]
    argv[argv.index("--episodes") + 1] = "1"
    expect_error(world, "ddpg", argv, "has already trained 2 episodes; --episodes 1 is fewer",
                 capsys)


@pytest.mark.parametrize("setting", ["seed=3", "actor_lr=3e-5", "checkpoint_every=5"])
def test_resume_refuses_other_settings(world, capsys, setting):
    expect_error(world, "ddpg", ["train", "--run-dir", "run", *TRAIN, "--set", setting],
                 "holds a different run", capsys)


@pytest.mark.parametrize("kwargs,message", [
    ({"pose_noise": float("nan")}, "pose_noise must be a finite number >= 0"),
    ({"pose_noise": -0.1}, "pose_noise must be a finite number >= 0"),
    ({"position_noise": float("inf")}, "position_noise must be a finite number >= 0"),
    ({"control_hz": float("nan")}, "control_hz must be a finite number > 0"),
    ({"control_hz": 0}, "control_hz must be a finite number > 0"),
    ({"control_hz": 7.0}, "control_hz must divide"),
    ({"episode_steps": 0}, "episode_steps must be a whole number >= 1"),
    ({"episode_steps": 2.5}, "episode_steps must be a whole number >= 1"),
    ({"width": 0}, "width must be a whole number of pixels"),
    ({"task": "Z"}, "unknown task 'Z'"),
    ({"render_mode": "human"}, "render_mode must be None"),
])
def test_env_refuses_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        arm.make_env(**kwargs)


# --- 4. nothing half-written, nothing overwritten by accident -------------------------------

def test_golden_out_equal_to_inputs(world, capsys):
    expect_error(world, "generator", ["golden", "cfg/tiny.toml", "--inputs", "tiny.in.npz",
                                      "--out", "./tiny.in.npz"], "is the same file as", capsys)


def test_inputs_out_equal_to_config(world, capsys):
    expect_error(world, "generator", ["inputs", "cfg/tiny.toml", "--out", "cfg/tiny.toml"],
                 "is the same file as the config", capsys)


def test_cosim_out_equal_to_inputs(world, capsys):
    expect_error(world, "cosim", ["run", "design", "--inputs", "tiny.in.npz", "--out",
                                  "tiny.in.npz"], "is the same file as --inputs", capsys)


def test_cosim_waves_equal_to_inputs(world, capsys):
    shutil.copy(world / "tiny.in.npz", world / "o.vcd")
    expect_error(world, "cosim", ["run", "design", "--inputs", "o.vcd", "--out", "o.npz",
                                  "--waves"], "the waveform o.vcd is the same file", capsys)


@pytest.mark.parametrize("out,message", [
    ("run", "--out run is a directory"), ("run/train.json", "is the same file as a file of run"),
    ("run/metrics.jsonl", "is the same file as a file of run"),
])
def test_evaluate_out_checked_first(world, capsys, out, message):
    expect_error(world, "ddpg", ["evaluate", "run", "--out", out], message, capsys)


def test_evaluate_unwritable_out_leaves_evaluation_json(world, capsys):
    (world / "blocker").write_text("")
    expect_error(world, "ddpg", ["evaluate", "run", "--out", "blocker/t.md"],
                 "cannot write blocker/t.md: blocker is not a directory", capsys)


def test_export_out_is_a_file(world, capsys):
    (world / "fw").write_text("")
    expect_error(world, "ddpg", ["export", "ckpt.npz", "--out", "fw"], "is not a directory",
                 capsys)


@pytest.mark.parametrize("clash", ["rtl", "report.html", "manifest.json"])
def test_generate_refuses_a_folder_that_is_not_a_design(world, capsys, clash):
    mine = world / "mine"
    mine.mkdir()
    if clash == "rtl":
        (mine / "rtl").mkdir()
        (mine / "rtl" / "my_own.sv").write_text("module my_own; endmodule\n")
        message = "not a generated design folder"
    elif clash == "manifest.json":
        (mine / "manifest.json").write_text("{ nope")
        message = "manifest.json is damaged"
    else:
        (mine / clash).write_text("<html>mine</html>")
        message = "not a generated design folder"
    expect_error(world, "generator", ["generate", "cfg/tiny.toml", "--out", "mine"], message,
                 capsys)


def test_render_keeps_the_old_png(world, capsys):
    (world / "a.png").write_bytes(b"\x89PNG good")
    for argv in (["A", "--out", "a.png", "--width", "0"],
                 ["A", "--out", "a.png", "--height", "100000"],
                 ["A", "--out", "a.png", "--policy", "ckpt_missing.npz"],
                 ["A", "--out", "a.png", "--seed", "-1"]):
        expect_error(world, "arm.render", argv, "", capsys)


def test_second_training_process_is_refused(world, capsys):
    with exclusive_lock(world / "run" / "train.lock", "run directory run"):
        argv = ["train", "--run-dir", "run", *TRAIN]
        argv[argv.index("--episodes") + 1] = "3"
        expect_error(world, "ddpg", argv, "run directory run is in use by another process "
                     f"(process {os.getpid()})", capsys, allowed=("run/train.lock",))


# --- 5. job files carry the design they were made for ---------------------------------------

@pytest.mark.parametrize("prog,argv", [
    ("generator", ["golden", "cfg/tiny.toml", "--inputs", "tiny_nearest.in.npz", "--out",
                   "o.npz"]),
    ("cosim", ["run", "design", "--inputs", "tiny_nearest.in.npz", "--out", "o.npz"]),
], ids=["golden", "cosim-run"])
def test_job_of_another_number_format_is_refused(world, capsys, prog, argv):
    expect_error(world, prog, argv, "numeric.rounding = 'nearest'; this design 'tiny'", capsys)


def test_job_of_another_network_is_refused(world, capsys):
    expect_error(world, "generator", ["golden", "cfg/tiny.toml", "--inputs", "paper.in.npz",
                                      "--out", "o.npz"], "was made for design 'paper'", capsys)


def test_damaged_job_record(world, capsys):
    with np.load(world / "tiny.in.npz") as data:
        arrays = {k: data[k] for k in data.files}
    arrays["__spec__"] = np.array("{oops")
    np.savez(world / "tiny.in.npz", **arrays)
    expect_error(world, "generator", ["golden", "cfg/tiny.toml", "--inputs", "tiny.in.npz",
                                      "--out", "o.npz"], "'__spec__' is damaged", capsys)


def test_jobs_without_a_record_and_other_hardware_still_load(world):
    spec = load_spec(world / "cfg" / "tiny.toml")
    load_job(spec, world / "plain.in.npz")  # a file from another tool: not checked
    other_k = dataclasses.replace(spec, hardware=dataclasses.replace(spec.hardware, k=1))
    load_job(other_k, world / "tiny.in.npz")  # K does not change what a job computes
    with np.load(world / "tiny.in.npz") as data:
        assert str(data["__config_hash__"]) == spec.config_hash()
        assert set(META_KEYS) <= set(data.files)


# --- 6. arguments -------------------------------------------------------------------------

ARGS = [
    ("generator", ["inputs", "cfg/tiny.toml", "--seed", "-1", "--out", "o.npz"],
     "argument --seed: '-1' is not a whole number >= 0"),
    ("generator", ["demo", "cfg/tiny.toml", "--seed", "-1"], "'-1' is not a whole number >= 0"),
    ("cosim", ["demo", "cfg/tiny.toml", "--seed", "-1"], "'-1' is not a whole number >= 0"),
    ("cosim", ["timeline", "design", "--seed", "-1"], "'-1' is not a whole number >= 0"),
    ("ddpg", ["train", "--seed", "-1"], "argument --seed: '-1' is not a whole number >= 0"),
    ("arm.scripted", ["--seed", "-1"], "argument --seed: '-1' is not a whole number >= 0"),
    ("arm.render", ["A", "--out", "a.png", "--seed", "-1"], "'-1' is not a whole number >= 0"),
    ("ddpg", ["evaluate", "run", "--validation", "0"], "argument --validation: '0' is not a"),
    ("ddpg", ["evaluate", "run", "--validation", "x"], "argument --validation: 'x' is not a"),
    ("ddpg", ["evaluate", "run", "--test", "-3"], "argument --test: '-3' is not a whole"),
    ("ddpg", ["evaluate", "run", "--test", "10"], "--test 10: the protocol's test set holds"),
    ("arm.scripted", ["--episodes", "0"], "argument --episodes: '0' is not a whole number"),
    ("arm.scripted", ["--episodes", "-2"], "argument --episodes: '-2' is not a whole number"),
    ("arm.scripted", ["--task", "Q"], "unknown task 'Q'"),
    ("arm.render", ["Q", "--out", "a.png"], "unknown task 'Q'"),
    ("arm.render", ["A", "--out", "a.gif"], "must end in .mp4 or .png"),
    ("arm.render", ["A", "--out", "a.png", "--width", "-5"], "'-5' is not a whole number >= 1"),
    ("ddpg", ["train", "--episodes", "0"], "'0' is not a whole number >= 1"),
    ("ddpg", ["train", "--task", "Z"], "invalid choice: 'Z'"),
    ("ddpg", ["frobnicate"], "invalid choice: 'frobnicate'"),
    ("generator", ["frobnicate"], "invalid choice: 'frobnicate'"),
    ("generator", ["golden", "cfg/tiny.toml"], "the following arguments are required: --inputs"),
    ("generator", ["generate", "cfg/tiny.toml", "--backend", "vhdl"], "unknown backend 'vhdl'"),
    ("generator", ["synth", "design", "--jobs", "0"], "argument --jobs: '0' is not a whole"),
    ("generator", ["synth", "design", "--timeout", "nan"], "'nan' is not a finite number > 0"),
    ("generator", ["synth", "design", "--target", "asic"], "unknown synthesis target 'asic'"),
    ("cosim", ["run", "design", "--inputs", "tiny.in.npz", "--out", "o.npz", "--sim", "vcs"],
     "invalid choice: 'vcs'"),
    ("ddpg", ["evaluate", "nowhere"], "nowhere is not a training run directory"),
    ("ddpg", ["export", "nowhere.npz"], "checkpoint not found: nowhere.npz"),
    ("bench", ["--seeds", "0,-1"], "argument --seeds: '0,-1'"),
    ("bench", ["--only", "nothing"], "unknown section 'nothing'"),
    ("bench", ["--repeats", "0"], "argument --repeats: '0' is not a whole number >= 1"),
    ("bench", ["--report-only", "--out", "nowhere"], "cannot read nowhere/latest.json"),
    ("generator", ["generate", "cfg"], "config path is a directory"),
    ("generator", ["generate", "cfg/none.toml"], "config file not found"),
    ("generator", ["generate", "cfg/tiny.toml", "--out", "cfg/tiny.toml"],
     "exists and is not a directory"),
]


@pytest.mark.parametrize("prog,argv,message", ARGS,
                         ids=[f"{p}:{' '.join(a)[:40]}" for p, a, _ in ARGS])
def test_bad_arguments(world, capsys, prog, argv, message):
    expect_error(world, prog, argv, message, capsys)


# --- 7. tools: a failed build shows the tool's own lines and the log ------------------------

@pytest.mark.rtl
def test_broken_sv_shows_verilator_lines_and_the_log(world):
    sv = world / "design" / "rtl" / "fx_sat.sv"
    sv.write_text(sv.read_text() + "\nmodule broken(; endmodule\n")
    proc = subprocess.run(["nice", "-n", "10", sys.executable, "-m", "cosim", "run", "design",
                           "--inputs", "tiny.in.npz", "--out", "o.npz"],
                          capture_output=True, text=True, cwd=world, timeout=600,
                          env=os.environ | {"PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2, proc.stderr[-3000:]
    first, *rest = proc.stderr.splitlines()
    assert first.startswith("error: verilator build of pechain_top") and "the whole log is" in first
    log = Path(first.split("the whole log is ")[1])
    assert log.is_file() and "fx_sat.sv" in "\n".join(rest) and "%Error" in "\n".join(rest)
    assert "Traceback" not in proc.stderr
    assert "building pechain_top" in proc.stdout  # it said what it was doing
    assert not (world / "o.npz").exists()


# --- what the hardening must not break ------------------------------------------------------

def test_generate_into_a_folder_of_another_design_removes_its_files(world, capsys):
    code, _, err = run_main("generator", ["generate", "cfg/nearest.toml", "--out", "design"],
                            capsys)
    assert code == 0, err
    d = world / "design"
    files = {p.name for p in (d / "rtl").glob("*.sv")}
    assert files == {line for line in (d / "rtl" / "files.f").read_text().split()}
    assert sorted(p.name for p in (d / "maxj").rglob("*.maxj")) == [
        "NearestKernel.maxj", "NearestManager.maxj"]
    assert run_main("generator", ["generate", "cfg/tiny.toml", "--out", "design"],
                    capsys)[0] == 0
    assert sorted(p.name for p in (d / "maxj").rglob("*.maxj")) == [
        "TinyKernel.maxj", "TinyManager.maxj"]
    assert {p.name for p in (d / "rtl").glob("*.sv")} == set(
        (d / "rtl" / "files.f").read_text().split())
    # --backend verilog keeps the MaxJ of the same design
    assert run_main("generator", ["generate", "cfg/tiny.toml", "--out", "design", "--backend",
                                  "verilog"], capsys)[0] == 0
    assert len(list((d / "maxj").rglob("*.maxj"))) == 2
    # a folder that holds none of the generator's names is fine (e.g. one with the config)
    (world / "proj").mkdir()
    shutil.copy(world / "cfg" / "tiny.toml", world / "proj")
    assert run_main("generator", ["generate", "proj/tiny.toml", "--out", "proj"], capsys)[0] == 0
    assert (world / "proj" / "tiny.toml").read_text() == (world / "cfg/tiny.toml").read_text()


def test_lowercase_task_everywhere(world, capsys):
    args = ddpg.cli.build_parser().parse_args(["train", "--task", "b"])
    assert args.task == "B"
    from ddpg.train import TrainConfig, Trainer

    cfg = TrainConfig(task="c", episodes=1, design="cfg/paper.toml")
    assert Trainer(cfg, world / "r").cfg.task == "C"
    assert arm.make_env("d").task.name == "D"
    import gymnasium as gym

    assert gym.make("Arm-Relocate-v0", task="e").unwrapped.task.name == "E"


def test_missing_checkpoints_folder_is_recreated_and_the_lock_released(world, capsys):
    shutil.rmtree(world / "run" / "checkpoints")
    argv = ["train", "--run-dir", "run", *TRAIN]
    argv[argv.index("--episodes") + 1] = "3"
    code, out, err = run_main("ddpg", argv, capsys)
    assert code == 0, err
    assert sorted(p.name for p in (world / "run" / "checkpoints").iterdir()) == ["ep00003.npz"]
    rows = [json.loads(r) for r in (world / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [r["episode"] for r in rows] == [0, 1, 2]
    assert not (world / "run" / "train.lock").exists()
    assert json.loads((world / "run" / "train.json").read_text())["config"]["episodes"] == 3


def test_a_line_cut_off_by_a_kill_is_dropped_on_resume(world, capsys):
    path = world / "run" / "metrics.jsonl"
    path.write_text(path.read_text() + '{"episode": 2, "ret')  # killed mid-write
    assert run_main("ddpg", ["train", "--run-dir", "run", *TRAIN], capsys)[0] == 0
    assert [json.loads(r)["episode"] for r in path.read_text().splitlines()] == [0, 1]


def test_exported_firmware_builds_and_is_bit_exact_on_the_host(world, capsys):
    code, out, err = run_main("ddpg", ["export", "ckpt.npz", "--out", "fw", "--check"], capsys)
    assert code == 0, err
    assert "bit-exact with the golden actor on 600 raw observations" in out
    assert "bit-exact through the control loop" in out
    assert (world / "fw" / "host_board.c").is_file()


def test_long_builds_say_so(capsys):
    from generator.contract.progress import heartbeat

    with heartbeat("building x", "about a minute", every=0.05):
        import time

        time.sleep(0.2)
    out = capsys.readouterr().out
    assert out.startswith("building x ... (about a minute)\n")
    assert "  ... still building x (" in out and "  done in " in out
