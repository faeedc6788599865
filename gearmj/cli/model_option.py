"""``--train FILE``: the model a sub-command works on, the paper's pair or a gear train.

Without ``--train`` the model is the bundled pair (``--params`` and ``--set NAME=VALUE`` set
:class:`GearParams`; DOFs in Eq. 11's names).  With ``--train`` it is the generated model of
the description; ``--set SECTION.WHICH.KEY=VALUE`` then sets any numeric key of the file and
``--params`` is refused.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence

from gearmj.analytic.errors import InputError
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.excitation.spectra import ErrorSpectrum, PsdReading
from gearmj.analytic.lti.system import LinearSystem
from gearmj.analytic.description.schema import Train, as_train
from gearmj.analytic.description.files import load_train
from gearmj.analytic.lti.assembly import force_outputs, mesh_spectra

from gearmj.cli.options import params_from, spectrum_from
from gearmj.model.build import system_of, with_mesh_stiffness

__all__ = ["add_train_option", "ModelChoice", "model_from", "model_of", "source_from",
           "any_error_option", "spectra_from"]


def add_train_option(p: argparse.ArgumentParser) -> None:
    """``--train FILE.toml``."""
    p.add_argument("--train", metavar="FILE.toml",
                   help="gear-train description instead of the paper's pair (docs/trains.md), "
                        "or a REXS model FILE.rexs/.rexsj/.rexsz derived with the defaults "
                        "of 'gearmj import' (docs/rexs.md); --set then takes "
                        "SECTION.WHICH.KEY=VALUE, e.g. gear.g2.mass_kg=2.8")


@dataclasses.dataclass(frozen=True, eq=False)
class ModelChoice:
    """The system extracted from the MuJoCo model, its force outputs and the description it
    was built from (the pair's parameters or the train, with the mesh stiffnesses it was
    built with)."""

    system: LinearSystem
    forces: OutputMap
    description: GearParams | Train

    @property
    def train(self) -> Train | None:
        """The train, or None for the packaged pair."""
        return self.description if isinstance(self.description, Train) else None

    def source_keys(self) -> dict[str, str]:
        """The JSON keys that name the description's file: ``{"train": FILE}`` for a
        train, none for the packaged pair."""
        return {} if self.train is None else {"train": self.train.source}


def source_from(args: argparse.Namespace) -> GearParams | Train:
    """The description chosen by ``--train`` / ``--params`` / ``--set``, not yet built: the
    packaged pair's parameters or the train.

    Raises
    ------
    InputError
        For bad parameters or a bad description, or ``--params`` together with ``--train``.
    """
    if getattr(args, "train", None) is None:
        return params_from(args)
    if getattr(args, "params_file", None) is not None:
        raise InputError("--params sets the paper's pair; with --train use "
                         "--set SECTION.WHICH.KEY=VALUE")
    return load_train(args.train, assignments=args.assignments)


def model_of(description: GearParams | Train, *,
             mesh_k: Sequence[float] | None = None) -> ModelChoice:
    """Build and extract the model of a description (see :func:`source_from`).

    Parameters
    ----------
    description : GearParams or Train
        The packaged pair's parameters or a train.
    mesh_k : sequence of float, optional
        Mesh stiffness of each mesh [N/m] in place of the description's (a time-varying
        stiffness's cycle mean).
    """
    if mesh_k is not None:
        description = with_mesh_stiffness(description, mesh_k)
    system = system_of(description)
    return ModelChoice(system, force_outputs(description, system), description)


def model_from(args: argparse.Namespace) -> ModelChoice:
    """Build and extract the model chosen by ``--train`` / ``--params`` / ``--set``.

    Raises
    ------
    InputError
        For bad parameters or a bad description, ``--params`` together with ``--train``, or
        a mesh on the ``geometry`` stiffness model: its cycle mean depends on the torque,
        which a constant-mesh command does not have (the LPTV method takes it).
    """
    description = source_from(args)
    for m in as_train(description).meshes:
        if m.stiffness_model == "geometry":
            raise InputError(f"{description.source}: [mesh.{m.name[5:]}] stiffness_model = "
                             "'geometry': its k_eff depends on the torque, which this "
                             "constant-mesh command has no option for; run gearmj analytic or "
                             "runup --train with --input-torque, or set another model")
    return model_of(description)


def any_error_option(args: argparse.Namespace) -> bool:
    """Whether ``--error-sd``, ``--psd-level`` or ``--psd-file`` was given."""
    return any(getattr(args, k, None) is not None for k in ("error_sd", "psd_level", "psd_file"))


def spectra_from(args: argparse.Namespace, choice: ModelChoice) -> tuple[ErrorSpectrum, ...]:
    """One error spectrum per mesh: the description's own, else the command line's.

    Raises
    ------
    InputError
        When a mesh is left without a spectrum, or an option is bad.
    """
    default = spectrum_from(args) if any_error_option(args) else None
    if choice.train is None:
        if default is None:
            raise InputError("give one of --error-sd, --psd-level or --psd-file")
        return (default,)
    # --psd-reading also applies to the error_sd_m keys of the description's meshes
    reading = PsdReading(args.psd_reading or PsdReading.TWO_SIDED.value)
    return mesh_spectra(choice.train, default, reading=reading)
