"""Build flows: generate, Yosys synthesis, the design report."""
