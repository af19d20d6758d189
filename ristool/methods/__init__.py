"""Beamformer back ends. Each maps channels to a `Solution` (precoder F and the RIS phases)."""

from ristool.methods.base import Solution, get_method

__all__ = ["Solution", "get_method"]
