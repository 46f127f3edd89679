"""Perceptual Associative Memory: nodes, links, feature bindings and the percept (Dong 2016, ch. 2)."""

from .core import (
    BaseLevelLearningParams,
    FeatureBinding,
    PamLink,
    PamNode,
    PerceptionCore,
    PerceptionParams,
    SemanticAttribute,
)

__all__ = [
    "BaseLevelLearningParams",
    "FeatureBinding",
    "PamLink",
    "PamNode",
    "PerceptionCore",
    "PerceptionParams",
    "SemanticAttribute",
]
