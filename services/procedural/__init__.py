"""Procedural Memory and Action Selection: schemes, behaviors, the selected behavior (basic or Maes' network)."""

from .behavior_network import BehaviorNetwork, BehaviorNetworkParams, Module
from .core import (
    BasicSelection,
    CheckPoint,
    Expectation,
    NetworkSelection,
    ProceduralCore,
    ProceduralParams,
    Scheme,
)

__all__ = [
    "BasicSelection",
    "BehaviorNetwork",
    "BehaviorNetworkParams",
    "CheckPoint",
    "Expectation",
    "Module",
    "NetworkSelection",
    "ProceduralCore",
    "ProceduralParams",
    "Scheme",
]
