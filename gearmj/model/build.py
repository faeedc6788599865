"""The MuJoCo model of any description, and the matrices read from it.

A description is the packaged pair's :class:`~gearmj.analytic.description.params.GearParams`
(compiled from the hand-written MJCF, :mod:`gearmj.model.template`; DOFs in Eq. 11's names)
or a :class:`~gearmj.analytic.description.schema.Train` (an ``MjSpec`` generated from it,
:mod:`gearmj.model.spec`; DOFs in its own names).  This module is the one place the model
layer tells them apart: callers compile, extract and change mesh stiffnesses through it,
whatever the description.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import TypeAlias

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import Train
from gearmj.analytic.lti.system import LinearSystem

from gearmj.model.extract import extract_system
from gearmj.model.spec import TrainModel, build_train_model, extract_train_system
from gearmj.model.template import GearModel, Integrator, build_model

__all__ = ["Description", "Compiled", "with_mesh_stiffness", "compile_description",
           "extract", "system_of"]

#: a model's description: the packaged pair's parameters or a train
Description: TypeAlias = GearParams | Train
#: a compiled model of either
Compiled: TypeAlias = GearModel | TrainModel


def with_mesh_stiffness(description: Description, mesh_k: Sequence[float]) -> Description:
    """The description with mesh ``m``'s stiffness set to ``mesh_k[m]`` [N/m] (one per mesh,
    in ``[[mesh]]`` order; the pair has one, ``k_t``)."""
    if isinstance(description, GearParams):
        (k,) = mesh_k
        return description.replace(k_t=float(k))
    if len(mesh_k) != len(description.meshes):
        raise ValueError(f"{len(mesh_k)} stiffnesses for {len(description.meshes)} meshes")
    return dataclasses.replace(description, meshes=tuple(
        dataclasses.replace(m, stiffness_n_m=float(k))
        for m, k in zip(description.meshes, mesh_k)))


def compile_description(description: Description, *, timestep_s: float | None = None,
                        integrator: Integrator | None = None) -> Compiled:
    """Compile the model of ``description`` (``timestep_s`` [s] and ``integrator`` override
    the model's own options).

    Raises
    ------
    InputError
        When MuJoCo refuses a train's values.
    """
    if isinstance(description, GearParams):
        return build_model(description, timestep_s=timestep_s, integrator=integrator)
    return build_train_model(description, timestep_s=timestep_s, integrator=integrator)


def extract(compiled: Compiled) -> LinearSystem:
    """M, C, K and the mesh rows of a compiled model, in its DOF order."""
    if isinstance(compiled, GearModel):
        return extract_system(compiled)
    return extract_train_system(compiled)


def system_of(description: Description, *,
              mesh_k: Sequence[float] | None = None) -> LinearSystem:
    """The matrices of ``description``'s compiled model (mesh stiffnesses ``mesh_k`` [N/m]
    in place of the description's, when given)."""
    if mesh_k is not None:
        description = with_mesh_stiffness(description, mesh_k)
    return extract(compile_description(description))
