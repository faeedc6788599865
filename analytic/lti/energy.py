"""Modal strain energy: how much of each mode's elastic energy every element stores.

The stiffness matrix of a gear train is a sum of element terms, ``K = sum_e k_e s_e s_e^T``,
with ``s_e`` the element's deformation direction (a bearing: ``e_y`` of its gear; a shaft:
``e_a - e_b`` of its two rotations; a mesh: its row ``J_m`` of Eq. 9).  In mode ``phi`` the
element stores ``U_e = k_e (s_e . phi)^2 / 2`` and the whole model ``U = phi^T K phi / 2``,
so the share ``U_e / U`` says which element a mode lives in: the element to stiffen (or to
damp) to move or quieten that mode.

The shares of a mode add up to 1 exactly when the element list reproduces ``K``; the
denominator here is the model's own ``phi^T K phi`` (not the sum of the element terms), so
:attr:`ModalEnergy.sum_error` measures that completeness and is not 0 by construction.  The
rigid-body mode stores no strain energy and has no shares.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.description.schema import Train
from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.assembly import mesh_rows

__all__ = ["ElementKind", "Element", "ModalEnergy", "train_elements", "modal_energy_shares"]

#: a mode whose strain energy is below this fraction of the largest one is rigid
RIGID_RTOL = 1e-9


class ElementKind(enum.Enum):
    """What an elastic element is."""

    BEARING = "bearing"
    SHAFT = "shaft"
    MESH = "mesh"


@dataclasses.dataclass(frozen=True, eq=False)
class Element:
    """One spring of the model, ``k (s . x)^2 / 2`` of strain energy.

    Attributes
    ----------
    name : str
        ``bearing_<gear>``, ``shaft_<i>`` or ``mesh_<i>``.
    kind : ElementKind
    stiffness : float
        ``k`` [N/m or N m/rad].
    direction : ndarray, shape (n,)
        ``s``: the element's deformation per unit of each DOF [m/m, m/rad or rad/rad].
    """

    name: str
    kind: ElementKind
    stiffness: float
    direction: NDArray[np.float64]


def train_elements(train: Train) -> tuple[Element, ...]:
    """Every bearing, shaft and mesh of ``train`` as an :class:`Element` (DOFs of ``train``)."""
    index = {d: i for i, d in enumerate(train.dofs)}
    n = len(index)
    out = []
    for g in train.gears:
        s = np.zeros(n)
        s[index[train.slide(g.name)]] = 1.0
        out.append(Element(f"bearing_{g.name}", ElementKind.BEARING, g.bearing_stiffness_n_m, s))
    for sh in train.shafts:
        s = np.zeros(n)
        s[index[train.hinge(sh.ends[0])]] += 1.0
        s[index[train.hinge(sh.ends[1])]] -= 1.0
        out.append(Element(sh.name, ElementKind.SHAFT, sh.stiffness_nm_rad, s))
    for mesh, row in zip(train.meshes, mesh_rows(train)):
        out.append(Element(mesh.name, ElementKind.MESH, mesh.stiffness_n_m, row))
    return tuple(out)


@dataclasses.dataclass(frozen=True, eq=False)
class ModalEnergy:
    """Strain-energy shares of every elastic mode in every element.

    Attributes
    ----------
    elements : tuple of str
        Element names (columns of ``shares``).
    kinds : tuple of str
        Their :class:`ElementKind` values.
    modes : tuple of int
        Indices of the elastic modes (rows of ``shares``) in the mode list given.
    natural_frequencies_hz : ndarray, shape (nmode,)
        Their natural frequencies [Hz].
    shares : ndarray, shape (nmode, nelem)
        ``U_e / U`` of each mode [-].
    sum_error : ndarray, shape (nmode,)
        ``|sum_e U_e / U - 1|`` of each mode [-].
    """

    elements: tuple[str, ...]
    kinds: tuple[str, ...]
    modes: tuple[int, ...]
    natural_frequencies_hz: NDArray[np.float64]
    shares: NDArray[np.float64]
    sum_error: NDArray[np.float64]

    def dominant(self, row: int) -> str:
        """Name of the element holding the largest share of mode row ``row``."""
        return self.elements[int(np.argmax(self.shares[row]))]

    def to_json(self) -> dict:
        """JSON-able mapping."""
        return {"elements": list(self.elements), "kinds": list(self.kinds),
                "modes": list(self.modes),
                "natural_frequencies_hz": self.natural_frequencies_hz.tolist(),
                "shares": self.shares.tolist(), "sum_error": self.sum_error.tolist()}


def modal_energy_shares(K: ArrayLike, elements: tuple[Element, ...], mode_shapes: ArrayLike,
                        natural_frequencies_hz: ArrayLike) -> ModalEnergy:
    """Share of each elastic mode's strain energy stored in each element.

    Parameters
    ----------
    K : array_like, shape (n, n)
        The model's stiffness matrix [N/m, N m/rad, ...].
    elements : tuple of Element
        The springs that make up ``K`` (:func:`train_elements`).
    mode_shapes : array_like, shape (n, nmode)
        Column ``j`` is mode ``j`` (any normalisation: shares are ratios).
    natural_frequencies_hz : array_like, shape (nmode,)
        Natural frequency of each column [Hz] (carried into the result).

    Raises
    ------
    InputError
        When the shapes do not fit together or no element is given.
    """
    K = np.asarray(K, float)
    phi = np.asarray(mode_shapes, float)
    fn = np.asarray(natural_frequencies_hz, float)
    n = K.shape[0]
    if K.shape != (n, n) or phi.ndim != 2 or phi.shape[0] != n or fn.shape != (phi.shape[1],):
        raise InputError(f"modal energy: K {K.shape}, mode shapes {phi.shape} and "
                         f"frequencies {fn.shape} do not fit together")
    if not elements or any(e.direction.shape != (n,) for e in elements):
        raise InputError(f"modal energy: give at least one element with {n} direction entries")
    total = np.einsum("ij,ik,kj->j", phi, K, phi)
    elastic = np.flatnonzero(total > RIGID_RTOL * np.max(np.abs(total)))
    S = np.array([e.direction for e in elements])                  # (nelem, n)
    k = np.array([e.stiffness for e in elements])
    strain = k[None, :] * (phi[:, elastic].T @ S.T) ** 2             # (nmode, nelem)
    shares = strain / total[elastic, None]
    return ModalEnergy(tuple(e.name for e in elements), tuple(e.kind.value for e in elements),
                       tuple(int(j) for j in elastic), fn[elastic], shares,
                       np.abs(shares.sum(axis=1) - 1.0))
