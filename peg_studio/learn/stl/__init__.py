"""STL: syntax, parser and robustness semantics."""
