"""requirements.lock pins every package make installs, and make installs from it."""

from __future__ import annotations

import re
import tomllib

from conftest import ROOT


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _pins() -> dict[str, str]:
    pins: dict[str, str] = {}
    for line in (ROOT / "requirements.lock").read_text(encoding="utf-8").splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        m = re.fullmatch(r"([A-Za-z0-9_.-]+)==([A-Za-z0-9_.+!-]+)", line.strip())
        assert m, f"requirements.lock: {line!r} is not NAME==VERSION"
        name = _norm(m.group(1))
        assert name not in pins, f"requirements.lock pins {name} twice"
        pins[name] = m.group(2)
    return pins


def test_every_direct_dependency_is_pinned():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras = project["optional-dependencies"]
    wanted = list(project["dependencies"])
    for extra in ("test", "eda", "sweep", "dev"):  # what make installs ('.[dev]')
        wanted += [r for r in extras[extra] if not r.startswith("pechain")]
    pins = _pins()
    missing = [r for r in wanted if _norm(re.split(r"[<>=!~\[; ]", r)[0]) not in pins]
    assert not missing, f"requirements.lock does not pin {missing}: run make lock"
    for name in ("numpy", "mujoco", "gymnasium", "threadpoolctl"):
        assert name in pins


def test_make_installs_from_the_lock():
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"pip install --quiet -c \$\(LOCK\) -e '\.\[dev\]'", makefile)
    assert "LOCK := requirements.lock" in makefile
