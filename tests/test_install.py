"""The package installs: a wheel of the checkout, installed on its own (not editable), finds its
templates and firmware through importlib.resources and writes the same files as the checkout."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, ROOT

from ddpg.nets import init_net
from ddpg.state import save_state
from generator.contract.spec import load_spec

pytestmark = pytest.mark.slow

# where the wheel is built from: the checkout minus what git ignores (build output, venv, ...)
_NOT_SOURCE = shutil.ignore_patterns(".git", ".venv", "hw_out", "build", "sim_build", "runs",
                                     "*.egg-info", "__pycache__", ".*_cache", ".hypothesis")

# What a Python process imports, where from, and whether it has the editable install's finder.
_PROBE = """
import json, sys
import ddpg, generator, generator.firmware, generator.templates
from generator.emit import templating
mappings = [getattr(sys.modules.get(getattr(f, "__module__", "")), "MAPPING", None)
            for f in sys.meta_path]
print(json.dumps({
    "modules": {m.__name__: m.__file__ for m in
                (generator, generator.templates, generator.firmware, ddpg)},
    "templates": str(templating.template_folder("verilog")),
    "editable_finder": [m["generator"] for m in mappings
                        if isinstance(m, dict) and "generator" in m],
}))
"""


def _run(args: list[str], cwd: Path, site: Path | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if site is not None:
        env["PYTHONPATH"] = str(site)
    proc = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The wheel of the checkout, installed with ``pip install --target`` (no dependencies)."""
    # built offline with the venv's own setuptools (the test extra pins one with bdist_wheel)
    major, minor = (int(x) for x in version("setuptools").split(".")[:2])
    assert (major, minor) >= (70, 1), "pip install -e '.[test]' (setuptools>=70.1)"
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"  # a copy, so the build writes nothing into the checkout
    shutil.copytree(ROOT, src, ignore=_NOT_SOURCE)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input"]
    subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp / "wheel"), str(src)], check=True, capture_output=True)
    (wheel,) = (tmp / "wheel").glob("pechain-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"generator/templates/verilog/top.sv.j2", "generator/templates/maxj/kernel.maxj.j2",
            "generator/templates/firmware/policy.c.j2", "generator/firmware/control_loop.c",
            "generator/templates/constraints/clock.sdc.j2",
            "generator/templates/constraints/clock.xdc.j2",
            "generator/templates/timing/harness.sv.j2",
            "cosim/harness/stream_harness.cpp", "arm/arm.xml"} <= names
    assert not any(n.startswith(("tests/", "templates/", "firmware/")) for n in names)
    # every module of the checkout's packages, i.e. no subpackage missing from pyproject.toml
    modules = {str(p.relative_to(src)) for top in ("generator", "cosim", "arm", "ddpg", "bench")
               for p in (src / top).rglob("*.py")}
    assert modules <= names, sorted(modules - names)
    subprocess.run([*pip, "install", "--no-deps", "-q", "--target", str(tmp / "site"),
                    str(wheel)], check=True, capture_output=True)
    return tmp / "site"


def test_installed_copy_is_imported(site, tmp_path):
    """PYTHONPATH wins over the venv's editable install; without it the checkout is used."""
    installed = json.loads(_run(["-c", _PROBE], tmp_path, site).stdout)
    for name, path in installed["modules"].items():
        assert Path(path).is_relative_to(site), name
    assert Path(installed["templates"]).is_relative_to(site)
    editable = json.loads(_run(["-c", _PROBE], tmp_path, None).stdout)
    assert Path(editable["modules"]["generator"]).is_relative_to(ROOT)
    assert editable["modules"]["generator.templates"] == str(ROOT / "templates" / "__init__.py")
    assert Path(editable["templates"]) == ROOT / "templates" / "verilog"
    # the venv's editable finder (make's pip install -e) is active in both processes: the
    # installed copy on PYTHONPATH is found first (sys.path before the appended meta-path finder)
    assert installed["editable_finder"] == editable["editable_finder"] == [str(ROOT / "generator")]


def test_installed_generate_matches_checkout(site, tmp_path):
    config = str(PAPER.resolve())
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    _run(["-m", "generator", "generate", config, "--out", str(tmp_path / "editable")], cwd, None)
    _run(["-m", "generator", "generate", config, "--out", str(tmp_path / "wheel")], cwd, site)
    editable, wheel = _files(tmp_path / "editable"), _files(tmp_path / "wheel")
    assert any(name.endswith(".sv") for name in wheel) and any(
        name.endswith(".maxj") for name in wheel)
    assert sorted(wheel) == sorted(editable)
    for name in editable:
        assert wheel[name] == editable[name], name


def test_installed_export_writes_firmware(site, tmp_path):
    spec = load_spec(PAPER)
    actor = init_net(spec.actor_sizes, np.random.default_rng(0), out_scale=0.5)
    ckpt = tmp_path / "ep00100.npz"
    save_state(ckpt, {"actor": actor, "episode": 100, "design_toml": PAPER.read_text(),
                      "task": "A", "backend": "fixed"})
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    _run(["-m", "ddpg", "export", str(ckpt), "--out", str(tmp_path / "wheel")], cwd, site)
    _run(["-m", "ddpg", "export", str(ckpt), "--out", str(tmp_path / "editable")], cwd, None)
    wheel = _files(tmp_path / "wheel")
    assert sorted(wheel) == ["control_loop.c", "policy.c", "policy.h"]
    assert wheel == _files(tmp_path / "editable")
    assert wheel["control_loop.c"] == (ROOT / "firmware" / "control_loop.c").read_bytes()
