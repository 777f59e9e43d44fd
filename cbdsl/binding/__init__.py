"""Binding: a checked policy + robot + world → bound controllers and composition trees."""

from cbdsl.binding.bound import Actuation, BoundPolicy, BoundStep

__all__ = ["Actuation", "BoundPolicy", "BoundStep"]
