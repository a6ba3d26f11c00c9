"""The numeric contract: spec, numerics, kernel semantics, file layout, golden model."""
