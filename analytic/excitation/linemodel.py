"""The production line model's data: components, sizing assumption, line blocks, the model.

The formulas and their sources are in the notes of :mod:`.production`; the line algebra that
builds a :class:`ProductionModel` is :mod:`.lines`.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.gearspeeds import GearSpec, own_tolerance_map
from gearmj.analytic.excitation.iso1328 import _check_class, _round_um, tolerances

__all__ = ["Component", "ProductionAssumption", "GearErrorSizes", "LineBlock",
           "ProductionModel", "runout_tolerance_m", "check_speed"]


class Component(enum.Enum):
    """The deviations the model contains."""

    RUNOUT = "runout"
    CUMULATIVE_PITCH = "cumulative-pitch"
    SINGLE_PITCH = "single-pitch"
    PROFILE = "profile"
    PROFILE_TOOTH = "profile-tooth"

    @classmethod
    def parse(cls, names: str) -> "tuple[Component, ...]":
        """Components from a comma-separated list (``"all"`` for every one).

        Raises
        ------
        InputError
            For a name the model does not know.
        """
        if names.strip() == "all":
            return tuple(cls)
        out = []
        for n in names.split(","):
            try:
                out.append(cls(n.strip()))
            except ValueError:
                raise InputError(f"unknown error component {n.strip()!r}; choose from "
                                 f"{', '.join(c.value for c in cls)} or all") from None
        return tuple(dict.fromkeys(out))


@dataclasses.dataclass(frozen=True)
class ProductionAssumption:
    """How tolerances become production SDs, and the model's extent.

    Parameters
    ----------
    sigma_span : float
        A tolerance spans ``+-sigma_span`` SD of production (default 3).
    mesh_harmonics : int
        Mesh harmonics ``M`` of the profile lines; the orders of a gear with ``z`` teeth run
        to ``K = M z + z // 2`` (so ``M >= 3`` covers three mesh harmonics and their sidebands).
    cumulative_orders : int
        Orders ``2 .. 1 + cumulative_orders`` carry the cumulative pitch.
    tooth_slope_share : float
        SD of the tooth-to-tooth scatter of the profile slope, as a share of the slope SD.
    components : tuple of Component
        The deviations included.

    Raises
    ------
    InputError
        For a span or share that is not positive, harmonics or orders outside 1-50, or an
        empty or wrong list of components.
    """

    sigma_span: float = 3.0
    mesh_harmonics: int = 3
    cumulative_orders: int = 4
    tooth_slope_share: float = 0.5
    components: tuple[Component, ...] = tuple(Component)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sigma_span) and self.sigma_span > 0):
            raise InputError(f"sigma span {self.sigma_span!r} must be > 0")
        for name in ("mesh_harmonics", "cumulative_orders"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 50:
                raise InputError(f"{name.replace('_', ' ')} {v!r} must be a whole number 1 to 50")
        if not (math.isfinite(self.tooth_slope_share) and self.tooth_slope_share >= 0):
            raise InputError(f"tooth slope share {self.tooth_slope_share!r} must be >= 0")
        bad = [c for c in self.components if not isinstance(c, Component)]
        if bad or not self.components:
            raise InputError(f"components must be a non-empty tuple of Component, got "
                             f"{self.components!r}")

    def describe(self) -> str:
        """One-line statement of the assumption."""
        n = self.sigma_span
        return (f"production: each ISO 1328 tolerance spans +-{n:g} SD (range tolerances "
                f"F_pT, f_falphaT, F_rT = {2 * n:g} SD; f_pT, f_HalphaT = {n:g} SD); "
                f"tooth slope scatter {self.tooth_slope_share:g} x slope SD; "
                f"{self.mesh_harmonics} mesh harmonics; components "
                f"{', '.join(c.value for c in self.components)}")


def runout_tolerance_m(quality_class: int, *, reference_diameter_m: float, module_m: float) -> float:
    """Runout tolerance ``F_rT`` after ISO 1328-2:1997 annex B [m] (see module notes).

    Raises
    ------
    InputError
        For a class, diameter or module outside the ISO 1328-1:2013 ranges used here.
    """
    a = _check_class(quality_class)
    tolerances(a, reference_diameter_m=reference_diameter_m, module_m=module_m)  # range check
    d_mm, m_mm = reference_diameter_m * 1e3, module_m * 1e3
    value_um = (0.24 * m_mm + 1.0 * math.sqrt(d_mm) + 5.6) * 2.0 ** ((a - 5) / 2)
    return _round_um(value_um) / 1e6


@dataclasses.dataclass(frozen=True)
class GearErrorSizes:
    """Tolerances of one gear and the SDs they give (both in metres).

    Attributes
    ----------
    name : str
        Gear label.
    tolerances_m : dict of str to float
        ``f_pT, F_pT, f_falphaT, f_HalphaT, F_rT`` [m].
    sd_m : dict of str to float
        SD of each modelled quantity along the LOA [m]: ``runout`` (eccentricity component),
        ``cumulative-pitch`` (at a point), ``single-pitch`` (tooth position), ``profile-slope``,
        ``profile-form``, ``profile-tooth`` (slope scatter).
    """

    name: str
    tolerances_m: dict[str, float]
    sd_m: dict[str, float]


@dataclasses.dataclass(frozen=True, eq=False)
class LineBlock:
    """Lines that depend on their own random variables only.

    The block adds ``coef @ v`` (or its conjugate, where ``conj``) to line ``line_index``.
    ``circular``: ``v`` are independent circular complex Gaussians with ``E|v|^2 = 1``;
    otherwise ``v`` are independent real standard normals.

    Attributes
    ----------
    circular : bool
    line_index : ndarray of int, shape (nl,)
        Rows of :attr:`ProductionModel.line_units`.
    conj : ndarray of bool, shape (nl,)
    coef : ndarray of complex, shape (nl, nmesh, nvar) [m]
    """

    circular: bool
    line_index: NDArray[np.int64]
    conj: NDArray[np.bool_]
    coef: NDArray[np.complex128]


@dataclasses.dataclass(frozen=True, eq=False)
class ProductionModel:
    """The random line model of a set of gears for one quality class.

    Attributes
    ----------
    quality_class : int or None
        The class of every gear without one of its own (None: each gear has its own).
    assumption : ProductionAssumption
    gears : tuple of GearSpec
    sizes : tuple of GearErrorSizes
    n_mesh : int
        Meshes the lines feed.
    denominator : int
        Line frequencies are ``line_units / denominator`` times the driving shaft frequency.
    line_units : ndarray of int, shape (nline,)
        Distinct line frequencies in those units, ascending.
    blocks : tuple of LineBlock
        Independent groups of lines (together they cover every random variable).
    """

    quality_class: int | None
    assumption: ProductionAssumption
    gears: tuple[GearSpec, ...]
    sizes: tuple[GearErrorSizes, ...]
    n_mesh: int
    denominator: int
    line_units: NDArray[np.int64]
    blocks: tuple[LineBlock, ...]

    def line_omega_rad_s(self, speed_rpm: float) -> NDArray[np.float64]:
        """Line frequencies [rad/s] at driving speed ``speed_rpm`` [rpm]."""
        return self.line_units * (check_speed(speed_rpm) / 60.0 * 2 * np.pi / self.denominator)

    def period_s(self, speed_rpm: float) -> float:
        """Common period of all lines (whole revolutions of every gear) [s]."""
        g = math.gcd(*(int(u) for u in self.line_units))
        return self.denominator / g * 60.0 / check_speed(speed_rpm)

    def mesh_frequency_hz(self, speed_rpm: float) -> dict[int, float]:
        """Mesh frequency ``z x shaft speed`` of every mesh [Hz]."""
        f = check_speed(speed_rpm) / 60.0
        return {g.mesh: float(g.teeth * g.speed_ratio * f) for g in self.gears}

    def gear_classes(self) -> dict[str, int | None]:
        """The ISO 1328 class each gear is made to (its own, else the model's; None for a
        gear that gives every tolerance itself)."""
        out = {}
        for g in self.gears:
            c = g.quality_class if g.quality_class is not None else (
                self.quality_class if g.takes_model_class else None)
            out[g.name] = None if c is None else int(c)
        return out

    def own_tolerances(self) -> dict[str, dict[str, float]]:
        """The tolerances [m] that gears give themselves, by gear and symbol (only gears
        that give some)."""
        return own_tolerance_map(self.gears)

    def describe(self) -> str:
        """One-line statement of the model and its assumption."""
        teeth = "/".join(str(g.teeth) for g in self.gears)
        classes = set(self.gear_classes().values())
        if len(classes) == 1:
            which = f"class {classes.pop()}"
        else:
            which = "classes " + ", ".join(f"{n} {'own' if c is None else c}"
                                           for n, c in self.gear_classes().items())
        own = "".join(f"; {n}'s own {', '.join(t)}" for n, t in self.own_tolerances().items())
        return f"{which}{own}, teeth {teeth}; {self.assumption.describe()}"

    def draw(self, rng: np.random.Generator, size: int | None = None) -> NDArray[np.complex128]:
        """Line amplitudes of one gearbox, shape (nline, nmesh) [m], or ``size`` of them.

        Parameters
        ----------
        rng : numpy.random.Generator
            The gearbox's own stream.
        size : int, optional
            Number of gearboxes; the result then has shape (size, nline, nmesh).
        """
        n = 1 if size is None else int(size)
        parts, rows = [], []
        for b in self.blocks:   # every line belongs to exactly one block
            nl, nm, nvar = b.coef.shape
            c = b.coef.reshape(nl * nm, nvar).T
            if b.circular:   # v = (x + i y) / sqrt(2): real matrix products, then combine
                x = rng.standard_normal((n, 2 * nvar)) / math.sqrt(2)
                m = np.concatenate([c, 1j * c])
            else:
                x = rng.standard_normal((n, nvar))
                m = c
            a = (x @ np.ascontiguousarray(m.real)
                 + 1j * (x @ np.ascontiguousarray(m.imag))).reshape(n, nl, nm)
            if np.any(b.conj):
                a = np.where(b.conj[None, :, None], np.conj(a), a)
            parts.append(a)
            rows.append(b.line_index)
        amp = np.empty((n, self.line_units.size, self.n_mesh), complex)
        amp[:, np.concatenate(rows)] = np.concatenate(parts, axis=1)
        return amp[0] if size is None else amp

    def line_covariance(self) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
        """``E[A A^H]`` and ``E[A A^T]`` of the flattened amplitudes (nline * nmesh) [m^2]."""
        n = self.line_units.size * self.n_mesh
        cov = np.zeros((n, n), complex)
        pcov = np.zeros((n, n), complex)
        for b in self.blocks:
            rows = (b.line_index[:, None] * self.n_mesh + np.arange(self.n_mesh)).ravel()
            c = b.coef.reshape(-1, b.coef.shape[2])
            cj = np.repeat(b.conj, self.n_mesh)
            if b.circular:   # E[v v^H] = I, E[v v^T] = 0; a conj row holds conj(c) conj(v)
                g = c @ c.conj().T
                pj, pk = ~cj[:, None], ~cj[None, :]
                cov[np.ix_(rows, rows)] += np.where(pj & pk, g, np.where(~pj & ~pk, np.conj(g), 0))
                pcov[np.ix_(rows, rows)] += np.where(pj & ~pk, g, np.where(~pj & pk, np.conj(g), 0))
            else:
                cov[np.ix_(rows, rows)] += c @ c.conj().T
                pcov[np.ix_(rows, rows)] += c @ c.T
        return cov, pcov

    def variance_m2(self) -> NDArray[np.float64]:
        """Expected time-averaged TE mean square of each mesh, ``sum E|A|^2 / 2`` [m^2]."""
        out = np.zeros(self.n_mesh)
        for b in self.blocks:
            out += 0.5 * np.sum(np.abs(b.coef) ** 2, axis=(0, 2))
        return out


def check_speed(speed_rpm: float) -> float:
    """``speed_rpm`` as a float [rpm] (raises InputError unless it is > 0)."""
    s = float(speed_rpm)
    if not (math.isfinite(s) and s > 0):
        raise InputError(f"speed {speed_rpm!r} rpm must be > 0")
    return s
