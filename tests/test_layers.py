"""The packages are layers that import only downward, and no modules import each other in a
cycle.

Lowest first: the ``generator`` root (``generator/__init__.py``: ``__version__`` only), then
``generator.contract`` < ``generator.hw`` < ``generator.emit`` < ``generator.flow`` <
``generator.cli`` and ``generator.__main__`` (the top of the generator), then ``cosim`` <
``arm`` < ``ddpg`` < ``bench``. A module may import from its own layer and from any layer
below. Every import counts: at module level, inside functions, under ``if TYPE_CHECKING:``;
relative imports are resolved to absolute names. Third-party and standard-library imports are
not looked at, and neither are the tests (they may import anything).

The checker reads the sources with ``ast`` (it imports nothing) and is itself tested on a small
synthetic tree, so that it cannot pass by finding nothing.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from conftest import ROOT

#: The layers, lowest first: (name, the modules in it). ``"pkg.**"`` is the package ``pkg``
#: and every module below it; any other pattern is one module.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("generator", ("generator",)),
    ("generator.contract", ("generator.contract.**",)),
    ("generator.hw", ("generator.hw.**",)),
    ("generator.emit", ("generator.emit.**",)),
    ("generator.flow", ("generator.flow.**",)),
    ("generator.cli", ("generator.cli", "generator.__main__")),
    ("cosim", ("cosim.**",)),
    ("arm", ("arm.**",)),
    ("ddpg", ("ddpg.**",)),
    ("bench", ("bench.**",)),
)
PACKAGES = ("generator", "cosim", "arm", "ddpg", "bench")


@dataclass(frozen=True)
class Import:
    source: str  # the importing module
    target: str  # the imported module (the longest first-party module the name starts with)
    path: str  # the importing file, relative to the tree's root
    line: int

    @property
    def where(self) -> str:
        return f"{self.path}:{self.line}"


@dataclass
class Tree:
    modules: dict[str, str]  # module name -> file
    imports: list[Import]


def module_name(path: str) -> str:
    """``generator/hw/plan.py`` -> ``generator.hw.plan``; a package is its ``__init__.py``."""
    parts = list(Path(path).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def scan(sources: dict[str, str]) -> Tree:
    """The modules of ``sources`` (file path relative to the root -> its text) and every
    import among them."""
    modules = {module_name(path): path for path in sorted(sources)}
    roots = {name.split(".")[0] for name in modules}

    def resolve(name: str) -> str | None:
        """The module ``name`` is, or the innermost first-party module it lies in."""
        while name:
            if name in modules:
                return name
            name = name.rpartition(".")[0]
        return None

    imports: list[Import] = []
    for module, path in modules.items():
        package = module if path.endswith("__init__.py") else module.rpartition(".")[0]
        for node in ast.walk(ast.parse(sources[path], filename=path)):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:  # from . import x, from ..a import b
                    base_parts = package.split(".")
                    up = node.level - 1
                    if up >= len(base_parts):
                        raise ValueError(f"{path}:{node.lineno}: relative import beyond the top")
                    base = ".".join(base_parts[: len(base_parts) - up])
                    base = f"{base}.{node.module}" if node.module else base
                else:
                    base = node.module or ""
                # from pkg import name: the submodule pkg.name when there is one, else pkg
                names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                         for alias in node.names]
            for name in names:
                if name.split(".")[0] not in roots:
                    continue  # standard library or third party
                target = resolve(name)
                if target is not None:
                    imports.append(Import(module, target, path, node.lineno))
    imports.sort(key=lambda i: (i.path, i.line, i.target))
    return Tree(modules, imports)


def read_tree(root: Path, packages: tuple[str, ...] = PACKAGES) -> dict[str, str]:
    return {p.relative_to(root).as_posix(): p.read_text(encoding="utf-8")
            for pkg in packages for p in sorted((root / pkg).rglob("*.py"))}


def layer_of(module: str, layers=LAYERS) -> int | None:
    """The index of ``module``'s layer (0 is the lowest), or None when it is in none."""
    for i, (_, patterns) in enumerate(layers):
        for pattern in patterns:
            if pattern.endswith(".**"):
                pkg = pattern[:-3]
                if module == pkg or module.startswith(pkg + "."):
                    return i
            elif module == pattern:
                return i
    return None


def unlayered(tree: Tree, layers=LAYERS) -> list[str]:
    """A line for each module that is in no layer, naming the files that import it."""
    out = []
    for module, path in tree.modules.items():
        if layer_of(module, layers) is None:
            users = sorted({i.where for i in tree.imports if i.target == module})
            out.append(f"{path}: {module} is in no layer"
                       + (f" (imported at {', '.join(users)})" if users else ""))
    return out


def upward_imports(tree: Tree, layers=LAYERS) -> list[str]:
    """A line for each import of a module in a higher layer than the importer's."""
    out = []
    for imp in tree.imports:
        src, dst = layer_of(imp.source, layers), layer_of(imp.target, layers)
        if src is not None and dst is not None and dst > src:
            out.append(f"{imp.where}: {imp.source} (layer {layers[src][0]}) imports "
                       f"{imp.target} (layer {layers[dst][0]}, higher)")
    return out


def import_cycles(tree: Tree) -> list[list[str]]:
    """One cycle ``[a, b, ..., a]`` for each set of modules that import each other (each
    strongly connected component of the import graph, self-imports included): the shortest
    one through the set's first module."""
    graph: dict[str, set[str]] = {m: set() for m in tree.modules}
    for imp in tree.imports:
        graph[imp.source].add(imp.target)

    def reachable(start: str) -> set[str]:
        """The modules ``start`` imports, directly or through others."""
        seen: set[str] = set()
        todo = list(graph[start])
        while todo:
            m = todo.pop()
            if m not in seen:
                seen.add(m)
                todo.extend(graph[m])
        return seen

    reach = {m: reachable(m) for m in graph}
    cycles: list[list[str]] = []
    done: set[str] = set()
    for first in sorted(graph):
        if first in done or first not in reach[first]:
            continue
        members = {m for m in reach[first] if first in reach[m]}
        done |= members
        # breadth first from `first` through the members until the way leads back to it
        paths = {first: [first]}
        frontier = [first]
        cycle: list[str] | None = None
        while cycle is None:
            following = []
            for m in frontier:
                for child in sorted(graph[m] & members):
                    if child == first:
                        cycle = cycle or paths[m] + [first]
                    elif child not in paths:
                        paths[child] = paths[m] + [child]
                        following.append(child)
            frontier = following
        cycles.append(cycle)
    return cycles


def describe_cycle(tree: Tree, cycle: list[str]) -> str:
    steps = []
    for a, b in zip(cycle, cycle[1:], strict=False):
        where = next(i.where for i in tree.imports if i.source == a and i.target == b)
        steps.append(f"{a} -> {b} ({where})")
    return f"{cycle}: " + ", ".join(steps)


@cache
def _tree() -> Tree:
    return scan(read_tree(ROOT))


# --- the checker on a synthetic tree ---------------------------------------------------------

SYNTHETIC = {
    "generator/__init__.py": '__version__ = "1"\n',
    "generator/contract/__init__.py": "",
    "generator/contract/spec.py": (
        "from typing import TYPE_CHECKING\n"
        "import numpy as np\n"
        "from .errors import ConfigError\n"
        "from generator import __version__\n"
        "def auto():\n"
        "    from generator.hw.autok import choose_k\n"  # line 6: upward, inside a function
        "    return choose_k\n"),
    "generator/contract/errors.py": "class ConfigError(ValueError): ...\n",
    "generator/hw/__init__.py": "",
    "generator/hw/autok.py": (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n"
        "    from ..contract.spec import DesignSpec\n"  # line 3: closes the cycle
        "from . import plan\n"),
    "generator/hw/plan.py": "import generator.contract.errors\n",
    "generator/cli.py": "from .hw import autok\nimport cosim.sim\n",  # line 2: upward
    "generator/__main__.py": "from .cli import main\n",
    "generator/stray.py": "",
    "cosim/__init__.py": "",
    "cosim/sim.py": "from generator.cli import main\n",
    "arm/__init__.py": "from arm.env import Env\n",
    "arm/env.py": "from arm import tasks\n",
    "arm/tasks.py": "from arm import tasks\n",  # imports itself
    "arm/policy.py": "def load():\n    import ddpg.export\n",
    "ddpg/__init__.py": "",
    "ddpg/export.py": "import arm\nfrom generator.contract.spec import auto\n",
}


def test_the_checker_finds_upward_imports_cycles_and_strays():
    tree = scan(SYNTHETIC)
    assert set(tree.modules) >= {"generator", "generator.contract.spec", "generator.hw.autok",
                                 "arm", "arm.env"}
    edges = {(i.source, i.target) for i in tree.imports}
    # relative imports, TYPE_CHECKING blocks, function bodies, "from pkg import submodule"
    assert {("generator.hw.autok", "generator.contract.spec"),
            ("generator.hw.autok", "generator.hw.plan"), ("generator.cli", "generator.hw.autok"),
            ("generator.contract.spec", "generator.contract.errors"),
            ("generator.hw.plan", "generator.contract.errors"),
            ("arm.env", "arm.tasks"), ("arm.policy", "ddpg.export")} <= edges
    assert not [e for e in edges if e[1] in ("numpy", "typing")]  # third party: ignored
    assert upward_imports(tree) == [
        "arm/policy.py:2: arm.policy (layer arm) imports ddpg.export (layer ddpg, higher)",
        "generator/cli.py:2: generator.cli (layer generator.cli) imports cosim.sim "
        "(layer cosim, higher)",
        "generator/contract/spec.py:6: generator.contract.spec (layer generator.contract) "
        "imports generator.hw.autok (layer generator.hw, higher)",
    ]
    cycles = import_cycles(tree)
    assert cycles == [
        ["arm.tasks", "arm.tasks"],
        ["cosim.sim", "generator.cli", "cosim.sim"],
        ["generator.contract.spec", "generator.hw.autok", "generator.contract.spec"],
    ]
    assert describe_cycle(tree, cycles[2]) == (
        "['generator.contract.spec', 'generator.hw.autok', 'generator.contract.spec']: "
        "generator.contract.spec -> generator.hw.autok (generator/contract/spec.py:6), "
        "generator.hw.autok -> generator.contract.spec (generator/hw/autok.py:3)")
    assert unlayered(tree) == ["generator/stray.py: generator.stray is in no layer"]


def test_the_checker_passes_a_layered_tree():
    clean = {path: text for path, text in SYNTHETIC.items()
             if path not in ("generator/stray.py", "arm/policy.py")}
    clean["generator/contract/spec.py"] = "from .errors import ConfigError\n"
    clean["generator/cli.py"] = "from .hw import autok\n"
    clean["arm/tasks.py"] = ""
    tree = scan(clean)
    assert len(tree.imports) >= 8
    assert upward_imports(tree) == [] and import_cycles(tree) == [] and unlayered(tree) == []


def test_the_real_tree_is_read():
    tree = _tree()
    assert {"generator", "generator.contract.spec", "generator.hw.plan", "generator.cli",
            "cosim.sim", "arm.env", "ddpg.train", "bench.run"} <= set(tree.modules)
    layers = {layer_of(i.target) for i in tree.imports}
    assert len(tree.imports) > 100 and len(layers) >= 8


# --- the tree ----------------------------------------------------------------------------------


def test_every_module_is_in_a_layer():
    strays = unlayered(_tree())
    assert not strays, "\n".join(strays)


def test_no_module_imports_a_higher_layer():
    upward = upward_imports(_tree())
    assert not upward, "imports of a higher layer:\n" + "\n".join(upward)


def test_no_import_cycles():
    tree = _tree()
    cycles = import_cycles(tree)
    assert not cycles, "import cycles:\n" + "\n".join(describe_cycle(tree, c) for c in cycles)


def test_arm_does_not_import_ddpg():
    """The arm is the environment; the trainer is built on it, never the other way round."""
    bad = [f"{i.where}: {i.source} imports {i.target}" for i in _tree().imports
           if layer_of(i.source) == layer_of("arm") and layer_of(i.target) == layer_of("ddpg")]
    assert not bad, "\n".join(bad)
