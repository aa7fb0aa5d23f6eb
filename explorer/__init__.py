"""The viser browser explorer (a thin layer over :mod:`solver`). Lands with issue 5."""
