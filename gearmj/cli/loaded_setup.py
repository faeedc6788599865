"""The time-varying mesh on any model: stiffness per mesh, operating point, system and load.

``gearmj analytic`` and ``gearmj runup`` with ``--mesh-stiffness`` (or torques, or a mesh with a
stiffness model of its own) build their case here, the same way for the packaged pair and a
``--train`` description: the pair is the one-mesh train of ``examples/paper_pair.toml``.

1. The description's train (the pair's is its one-mesh train,
   :func:`gearmj.analytic.description.schema.as_train`) gives the :class:`Drive`: bodies,
   speeds from the teeth, each mesh's own stiffness keys.
2. The command line fills in every mesh without keys of its own (``--mesh-stiffness``,
   ``--contact-ratio``, ``--stiffness-phase``); each mesh's stiffness comes from the one
   dispatch :func:`gearmj.analytic.lptv.meshstiffness.stiffness_from_keys`.
3. The operating point (``--input``, ``--load``, the torques, ``--speed-rpm`` at the input)
   gives the static load and the common period of the meshes.  A mesh on the ``geometry``
   model takes ``k_eff`` of its tooth geometry at its own static torque (the static mesh force
   of the constant-stiffness model under that load, times the driver's base radius;
   :func:`gearmj.analytic.lptv.geometrymesh.geometry_builder`); a rectangular mesh whose gears
   carry the geometry keys takes their exact contact ratio
   (:func:`gearmj.analytic.lptv.geometrymesh.exact_contact_ratio`).
4. The MuJoCo model is built with each stiffness's cycle mean and extracted (the source of
   truth for M, C, K); the bearing and mesh forces are its :class:`OutputMap`.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from gearmj.analytic.description.operating import (MeshKeys, OperatingPoint, drive_of,
                                                    operating_point)
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import as_train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lptv.meshstiffness import MeshStiffness, split_choice, stiffness_from_keys
from gearmj.analytic.lptv.geometrymesh import (exact_contact_ratio, geometry_builder,
                                               static_mesh_forces)
from gearmj.analytic.lptv.model import MeshError, torque_load
from gearmj.analytic.lti.outputs import OutputMap

from gearmj.cli.model_option import (ModelChoice, any_error_option, model_of, source_from,
                                     spectra_from)

__all__ = ["LoadedCase", "loaded_case", "any_own_stiffness"]


@dataclasses.dataclass(frozen=True, eq=False)
class LoadedCase:
    """Everything the LPTV method needs for one model at one input speed.

    Attributes
    ----------
    choice : ModelChoice
        System (built with the cycle-mean stiffnesses), force outputs and train.
    keys : tuple of MeshKeys
        Each mesh's resolved stiffness description.
    stiffness : tuple of MeshStiffness
        Each mesh's stiffness over its cycle.
    op : OperatingPoint
        Bodies, torques, common period and mesh frequencies.
    force : ndarray
        Static load on the DOFs [N m].
    spectra : tuple of ErrorSpectrum or None
        Each mesh's error (None: no error, the periodic response alone).
    geometry : dict
        Mesh name -> :class:`~gearmj.analytic.lptv.geometrymesh.GeometryMesh` of each mesh on
        the ``geometry`` model (its torque, static TE and load sharing).
    """

    choice: ModelChoice
    keys: tuple[MeshKeys, ...]
    stiffness: tuple[MeshStiffness, ...]
    op: OperatingPoint
    force: object
    spectra: tuple[ErrorSpectrum, ...] | None
    geometry: dict = dataclasses.field(default_factory=dict)

    @property
    def errors(self) -> tuple[MeshError | None, ...] | None:
        """Each mesh's periodic error from its static TE (geometry meshes, signed by the
        direction of their static load), None if no mesh has one."""
        if not self.geometry:
            return None
        return tuple(self.geometry[k.name].mesh_error() if k.name in self.geometry else None
                     for k in self.keys)

    @property
    def outputs(self) -> OutputMap:
        """Bearing and mesh forces."""
        return self.choice.forces

    def meshes_json(self, static_force: dict[str, float] | None = None) -> dict:
        """Per mesh: stiffness model, contact ratio, phase, frequency, order, static force."""
        out = {}
        for i, (k, s) in enumerate(zip(self.keys, self.stiffness)):
            out[k.name] = {"stiffness_model": k.model, "stiffness_source": k.source,
                           "contact_ratio": k.contact_ratio,
                           "stiffness_phase_rad": k.phase_rad,
                           "mean_stiffness_n_m": s.mean_n_per_m,
                           "stiffness_table_file": k.table_file,
                           "mesh_frequency_hz": self.op.mesh_frequencies_hz[i],
                           "cycles_per_common_period": self.op.orders[i]}
            if static_force is not None:
                out[k.name]["static_force_n"] = static_force[f"F_{k.name}"]
            gm = self.geometry.get(k.name)
            if gm is not None:
                out[k.name].update(
                    geometry_torque_nm=gm.loaded.torque_nm,
                    transverse_contact_ratio=gm.design.pair.transverse_contact_ratio,
                    min_stiffness_n_m=float(s.k_n_per_m.min()),
                    max_stiffness_n_m=float(s.k_n_per_m.max()),
                    te_peak_to_peak_m=gm.loaded.te_peak_to_peak_m,
                    periodic_error_peak_to_peak_m=float(np.ptp(gm.mesh_error_m())))
        return out

    def warn_unbalanced(self, command: str) -> None:
        """Say on stderr when the torques do not balance (the train then accelerates)."""
        op = self.op
        if abs(op.load_torque_nm - op.balancing_torque_nm) > 1e-9 * max(abs(op.load_torque_nm),
                                                                         1.0):
            print(f"gearmj {command}: torques {op.input_torque_nm:g} N m on {op.input_body} and "
                  f"{op.load_torque_nm:g} N m on {op.load_body} are not balanced (balance: "
                  f"{op.balancing_torque_nm:g} N m): figures are the elastic motion about the "
                  "accelerating train", file=sys.stderr)

    def warn_unloaded(self, command: str) -> None:
        """Say on stderr which meshes carry no static force although a torque is applied.

        In a branched train the load body (``--load``, default the last inertia) is on one
        branch; a branch that ends at another body takes no torque, so its meshes idle.  Under
        backlash, or errors larger than their (zero) static deflection, their teeth part, and
        a linear reference (LTI or LPTV) does not describe them.
        """
        op = self.op
        if op.input_torque_nm == 0.0 and op.load_torque_nm == 0.0:
            return
        f = np.abs(static_mesh_forces(self.choice.system, self.force))
        idle = [k.name for k, fm in zip(self.keys, f) if fm <= 1e-9 * f.max()]
        if idle and f.max() > 0:
            print(f"gearmj {command}: mesh{'es' if len(idle) > 1 else ''} {', '.join(idle)} "
                  f"carr{'y' if len(idle) > 1 else 'ies'} no static force: no torque acts on "
                  f"{'their branches' if len(idle) > 1 else 'its branch'} (the load is on "
                  f"{op.load_body}); unloaded teeth part under backlash or errors, where no "
                  "linear reference holds", file=sys.stderr)


def any_own_stiffness(args: argparse.Namespace) -> bool:
    """Whether a ``--train`` mesh names a time-varying stiffness model of its own."""
    if getattr(args, "train", None) is None:
        return False
    return any(m.stiffness_model not in (None, "constant")
               for m in as_train(source_from(args)).meshes)


def _refuse_unused(args: argparse.Namespace, keys: tuple[MeshKeys, ...]) -> None:
    cli = [k for k in keys if k.source == "command line"]
    if getattr(args, "contact_ratio", None) is not None and not any(
            k.model == "rectangular" for k in cli):
        raise InputError(f"--contact-ratio {args.contact_ratio:g}: no mesh takes the "
                         "rectangular model from the command line (--mesh-stiffness "
                         "rectangular)")
    if getattr(args, "stiffness_phase", None) is not None and sum(
            k.model != "constant" for k in keys) < 2:
        raise InputError(f"--stiffness-phase {args.stiffness_phase:g}: with fewer than two "
                         "time-varying meshes a phase only moves the time origin and changes "
                         "no figure")


def loaded_case(args: argparse.Namespace, *, speed_rpm: float, command: str) -> LoadedCase:
    """Build the :class:`LoadedCase` from the parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        ``--train``/``--set``/``--params``, ``--mesh-stiffness``, ``--contact-ratio``,
        ``--stiffness-phase``, ``--input``, ``--load``, the torques and the error options.
    speed_rpm : float
        Input speed [rpm] (the first speed of a run-up).
    command : str
        ``analytic`` or ``runup`` (for messages).

    Raises
    ------
    InputError
        For any bad or unused option, a mesh without a contact ratio, missing tooth numbers,
        a train without a short common period, or a speed that is not > 0.
    """
    description = source_from(args)
    view = as_train(description)
    drive = drive_of(view, exact_ratio=lambda i: exact_contact_ratio(view, i))
    kind, table = split_choice(args.mesh_stiffness)
    keys = drive.mesh_keys(model=kind, contact_ratio=getattr(args, "contact_ratio", None),
                           table_file=table, phase_rad=getattr(args, "stiffness_phase", None))
    _refuse_unused(args, keys)
    if not speed_rpm > 0:
        raise InputError(f"--speed-rpm {speed_rpm:g}: the time-varying mesh method needs a "
                         "speed > 0")
    if (getattr(args, "load", None) is not None and args.input_torque == 0
            and args.load_torque is None):
        raise InputError(f"--load {args.load}: no torque is given, so no body carries a load")
    op = operating_point(drive, speed_rpm=speed_rpm, input_torque_nm=args.input_torque,
                         load_torque_nm=args.load_torque, input_body=getattr(args, "input", None),
                         load_body=getattr(args, "load", None))
    torques = {op.input_dof: op.input_torque_nm, op.load_dof: -op.load_torque_nm}
    geometry, built = None, {}
    if any(k.model == "geometry" for k in keys):
        if isinstance(description, GearParams):
            raise InputError("--mesh-stiffness geometry: the packaged pair has no tooth "
                             "geometry; give a --train description with the gears' geometry "
                             "keys (e.g. examples/paper_gears.toml)")
        # the static mesh forces, hence the torques of the geometry model, from the
        # description's stiffnesses (statics fixes them; see geometrymesh)
        first = model_of(description)
        geometry, built = geometry_builder(description, first.system,
                                           torque_load(first.system, torques))
    stiffness = tuple(stiffness_from_keys(k, geometry=geometry) for k in keys)
    choice = model_of(description, mesh_k=[s.mean_n_per_m for s in stiffness])
    force = torque_load(choice.system, torques)
    has_own = any(m.has_error for m in view.meshes)
    if any_error_option(args) or has_own:
        spectra = spectra_from(args, choice)
    else:
        for k in ("band", "psd_reading"):
            if getattr(args, k, None) is not None:
                raise InputError(f"--{k.replace('_', '-')} needs --error-sd or --psd-level")
        spectra = None
    case = LoadedCase(choice, keys, stiffness, op, force, spectra, dict(built))
    case.warn_unbalanced(command)
    case.warn_unloaded(command)
    return case
