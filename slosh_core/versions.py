"""Versions of the model's numerics (a leaf: it imports nothing), part of every stored result's cache key."""

MODEL_VERSION = "1"
"""Changes whenever the numerics change, so that cached results of an older model are not reused."""
