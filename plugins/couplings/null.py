"""The null coupling: no force on its axis (a placeholder a protocol may name)."""

from __future__ import annotations

__all__ = ["Null"]


class Null:
    """Always 0 N."""

    __slots__ = ("axis",)

    def __init__(self, params, axis: str):
        self.axis = axis

    def __call__(self, signals, dt: float) -> float:
        return 0.0

    def reset(self) -> None:
        """Nothing to forget."""

    def __repr__(self) -> str:
        return f"Null(axis={self.axis!r})"
