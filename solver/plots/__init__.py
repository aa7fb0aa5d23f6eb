"""Matplotlib figures that read solver results (no computation here)."""
