"""The numeric contract: spec, numerics, kernel semantics, file layout, golden model; and the
boundary helpers every layer uses (errors, atomic writes and safe names, progress)."""
