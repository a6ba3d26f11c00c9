"""The Jinja2 environment every emitter renders its templates with, and the packaged files.

The source tree keeps the templates in ``templates/<kind>/`` and the firmware sources in
``firmware/``; the package maps them to ``generator.templates`` and ``generator.firmware``
(``pyproject.toml``), so they are found through :mod:`importlib.resources` the same way in
an editable install, an installed wheel and a zip.
"""

from __future__ import annotations

from importlib import resources
from importlib.resources.abc import Traversable

import jinja2
from jinja2.loaders import split_template_path

TEMPLATE_PACKAGE = "generator.templates"  # templates/ of the source tree
FIRMWARE_PACKAGE = "generator.firmware"  # firmware/ of the source tree


class TraversableLoader(jinja2.BaseLoader):
    """Templates from an :mod:`importlib.resources` folder (a real folder or one in a zip)."""

    def __init__(self, root: Traversable, encoding: str = "utf-8") -> None:
        self.root = root
        self.encoding = encoding

    def get_source(self, environment: jinja2.Environment, template: str):
        path = self.root
        for part in split_template_path(template):  # rejects '..' like FileSystemLoader
            path = path / part
        if not path.is_file():
            raise jinja2.TemplateNotFound(template)
        return path.read_text(encoding=self.encoding), str(path), lambda: True

    def list_templates(self) -> list[str]:
        found: list[str] = []

        def walk(folder: Traversable, prefix: str) -> None:
            for entry in folder.iterdir():
                if entry.is_dir():
                    walk(entry, f"{prefix}{entry.name}/")
                elif entry.name.endswith(".j2"):
                    found.append(prefix + entry.name)

        walk(self.root, "")
        return sorted(found)


def template_folder(kind: str) -> Traversable:
    """``templates/<kind>/`` (``verilog``, ``maxj``, ``firmware``) as packaged."""
    folder = resources.files(TEMPLATE_PACKAGE) / kind
    if not folder.is_dir():
        raise FileNotFoundError(f"no template folder {kind!r} in {TEMPLATE_PACKAGE}")
    return folder


def template_environment(kind: str, *, trim: bool = True) -> jinja2.Environment:
    """The templates of ``templates/<kind>/`` with StrictUndefined, so a template that names
    a missing value fails instead of emitting an empty string.

    ``trim`` sets Jinja2's ``trim_blocks`` and ``lstrip_blocks`` (on for the RTL and MaxJ
    templates; the firmware C templates are written for both off).
    """
    return jinja2.Environment(
        loader=TraversableLoader(template_folder(kind)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=trim,
        lstrip_blocks=trim,
        keep_trailing_newline=True,
        autoescape=False,
    )


def firmware_file(name: str) -> bytes:
    """A static file of ``firmware/`` (e.g. ``control_loop.c``), byte for byte."""
    path = resources.files(FIRMWARE_PACKAGE) / name
    if not path.is_file():
        raise FileNotFoundError(f"no file {name!r} in {FIRMWARE_PACKAGE}")
    return path.read_bytes()
