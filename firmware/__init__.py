"""Sources of the arm controller's firmware, packaged as ``generator.firmware`` (see
``generator/emit/templating.py``); this file only makes the folder an importable package."""
