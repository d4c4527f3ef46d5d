"""Generalized force terms: one class per physical effect.

A :class:`~yarn_env.physics.model.Model` holds the tuple of terms its scene asks for
and sums them; an effect that a scene does not list has no object and costs
nothing.
"""
from .base import ForceTerm
from .elastic import ElasticTerm
from .gravity import GravityTerm

__all__ = ["ForceTerm", "ElasticTerm", "GravityTerm"]
