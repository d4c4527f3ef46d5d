"""Generalized force terms: one class per physical effect.

A :class:`~yarn_env.physics.model.Model` holds the tuple of terms its scene asks for
and sums them; an effect that a scene does not list has no object and costs
nothing. Each effect's module registers its scene spec and builder
(:mod:`yarn_env.physics.effects`) and its compiled part (:mod:`yarn_env.physics.fused`);
importing this package registers the built-in ones, in the order of the compiled sum.
"""
from ..effects import EFFECTS
from .base import ForceTerm
from .elastic import ElasticTerm
from .gravity import GravitySpec, GravityTerm
from .viscosity import BENDING_RATES, VISCOSITY_MODELS, ViscositySpec
from .drag import MODELS as DRAG_MODELS, DragSpec
from .contact import ContactSpec
from . import cable  # noqa: F401 (the cable element's terms and compiled parts)
from . import rod  # noqa: F401 (the rod element's terms and compiled parts)

__all__ = ["EFFECTS", "ForceTerm", "ElasticTerm", "GravityTerm", "GravitySpec", "ViscositySpec",
           "DragSpec", "ContactSpec", "VISCOSITY_MODELS", "BENDING_RATES", "DRAG_MODELS"]
