"""eomgen's release: the one place it is written (pyproject.toml's version, checked by
tests/test_layers.py), read by the generated files' headers, the report and --version."""

__version__ = "0.1.0"
