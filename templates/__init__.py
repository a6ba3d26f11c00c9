"""Jinja2 templates of the emitters (``verilog/``, ``maxj/``, ``firmware/``), packaged as
``generator.templates`` (see ``generator/emit/templating.py``); this file only makes the
folder an importable package."""
