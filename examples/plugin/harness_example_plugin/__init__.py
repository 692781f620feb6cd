"""Example plugin package: the ``trolley`` case and the ``midpoint`` solver (see pyproject.toml)."""
