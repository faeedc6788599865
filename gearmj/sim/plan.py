"""What the Monte Carlo kernel takes and gives: the plan, a group's result, the run.

:class:`EnsemblePlan` holds everything a worker needs to simulate any rollout of one ensemble
(the model's description, the resolved configuration, the spectra, the force model and, for a
loaded run, the :class:`LoadedSetup`); it is picklable, so an executor may ship it to another
process.  :func:`gearmj.sim.kernel.simulate_group` turns a block of its rollouts into a
:class:`GroupResult`; :func:`gearmj.sim.runs.assemble` joins the groups into a
:class:`MonteCarloRun` (or one of its loaded forms in :mod:`gearmj.sim.runs`).

Plain frozen data: these classes compute nothing beyond a few derived counts, so the front-ends
that build plans, the kernel that runs them and the executors that carry them all sit above it.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import Train
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lti.outputs import OutputMap

from gearmj.sim.bias import IntegratorBias
from gearmj.sim.config import LoadedConfig, MonteCarloConfig
from gearmj.sim.stats import RolloutStats

__all__ = ["ForceModel", "LoadedSetup", "EnsemblePlan", "GroupResult", "MonteCarloRun"]


class ForceModel(enum.Enum):
    """How the mesh force enters the simulation."""

    LINEAR_ERROR = "linear-error"  #: error force in qfrc_applied, constant mesh stiffness
    TIME_VARYING = "time-varying"  #: k(t) through the mesh actuator, torques and error force
    BACKLASH = "backlash"          #: piecewise mesh in mjcb_passive (needs process workers)


@dataclasses.dataclass(frozen=True, eq=False)
class LoadedSetup:
    """The loaded operating point, resolved on the client (SI units, the model's DOF order).

    Attributes
    ----------
    config : gearmj.sim.config.LoadedConfig or None
        The operating point as a :class:`~gearmj.sim.config.LoadedConfig` of the packaged
        pair, when it was given as one (:func:`gearmj.sim.loaded.plan_loaded`), reported by
        the run; ``None`` otherwise (the per-mesh attributes describe every model).
    static_force : ndarray, shape (n,)
        Static load on the DOFs [N, N m] (the pair: ``[0, 0, 0, 0, M1, -M2]``).
    static_deflection : ndarray, shape (n,)
        Start state ``x`` [m, rad].
    static_mesh_deflection_m : float
        ``J . x`` of the first mesh [m].
    mesh_frequency_hz : float
        Mesh frequency of the first mesh [Hz].
    load_torque_nm : float
        Torque on the load body [N m].
    expected_acceleration_rad_s2 : float
        Rigid-train acceleration of the input DOF from the net torque [rad/s^2].
    control_variate : bool
        Compute each rollout's control (:mod:`gearmj.sim.control_variate`) in its group.
    stiffness : tuple of MeshStiffness
        Each mesh's ``k(t)``.
    mesh_frequencies_hz : tuple of float
        Each mesh's frequency [Hz].
    backlash_m : tuple of (float or None)
        Each mesh's gap [m], ``None`` for a mesh without one.
    input_dof : str
        DOF whose rigid acceleration is measured.
    mesh_errors : tuple of (MeshError or None)
        Each mesh's periodic error (a loaded static TE's equivalent error), added to that
        mesh's random error in every rollout (:mod:`gearmj.sim.periodicerror`); empty: none.
    orders : tuple of int
        Stiffness cycles of each mesh per common period.
    base_frequency_hz : float
        Fundamental of the common period [Hz] (mesh ``m`` turns at ``orders[m]`` times it).
    mesh_names : tuple of str
        Each mesh's name (the compiled system's).
    """

    config: LoadedConfig | None
    static_force: NDArray[np.float64]
    static_deflection: NDArray[np.float64]
    static_mesh_deflection_m: float
    mesh_frequency_hz: float
    load_torque_nm: float
    expected_acceleration_rad_s2: float
    control_variate: bool = True
    stiffness: tuple = ()
    mesh_frequencies_hz: tuple[float, ...] = ()
    backlash_m: tuple[float | None, ...] = ()
    input_dof: str = "theta_m"
    mesh_errors: tuple = ()
    orders: tuple[int, ...] = ()
    base_frequency_hz: float = 0.0
    mesh_names: tuple[str, ...] = ()

    @property
    def has_backlash(self) -> bool:
        """Whether any mesh has a gap."""
        return any(b is not None for b in self.backlash_m)


@dataclasses.dataclass(frozen=True, eq=False)
class EnsemblePlan:
    """Everything a worker needs to simulate any rollout of one ensemble (picklable).

    Attributes
    ----------
    spectrum : ErrorSpectrum
        Error PSD (two-sided per rad/s).
    config : MonteCarloConfig
        The configuration with ``transient_s`` and ``start`` resolved.
    description : GearParams or Train
        The model the worker compiles: the packaged pair's parameters or a train
        (:func:`gearmj.sim.strategies.compiled_linear`, or
        :func:`gearmj.sim.strategies.compiled_loaded` for a loaded plan; for a loaded run
        every mesh stiffness is its cycle mean).
    force : ForceModel
        The force strategy.
    dofs : tuple of str
        DOF names of the compiled system.
    n_steps : int
        Steps per rollout.
    first_kept : int
        Index of the first state (time ``(j + 1) dt``) that enters the statistics.
    block : int
        Welch block length [samples].
    loaded : LoadedSetup or None
        The loaded operating point (``TIME_VARYING`` and ``BACKLASH``).
    amplitude : float
        Power of two by which the error was divided for the simulation (``spectrum`` is the
        divided one); the joined statistics and trace are multiplied back
        (:func:`gearmj.sim.guards.amplitude_scale`; 1 for a loaded run, which is not linear).
    integrator_bias : IntegratorBias or None
        Predicted relative bias of each DOF's mean square at this step.
    mesh_spectra : tuple of ErrorSpectrum
        The error spectrum of every mesh (divided like ``spectrum``, which is mesh 0's);
        empty for a line excitation, which makes its own signals.
    outputs : OutputMap or None
        Outputs (bearing and mesh forces) streamed beside the DOFs, evaluated at every kept
        state from the state and the errors at its time; ``None``: DOFs only.
    """

    spectrum: ErrorSpectrum
    config: MonteCarloConfig
    description: GearParams | Train
    force: ForceModel
    dofs: tuple[str, ...]
    n_steps: int
    first_kept: int
    block: int
    loaded: LoadedSetup | None = None
    amplitude: float = 1.0
    integrator_bias: IntegratorBias | None = None
    mesh_spectra: tuple[ErrorSpectrum, ...] = ()
    outputs: OutputMap | None = None

    @property
    def params(self) -> GearParams | None:
        """The packaged pair's parameters, or None for a train."""
        return self.description if isinstance(self.description, GearParams) else None

    @property
    def train(self) -> Train | None:
        """The train, or None for the packaged pair."""
        return self.description if isinstance(self.description, Train) else None

    @property
    def spectra(self) -> tuple[ErrorSpectrum, ...]:
        """The error spectrum of every mesh."""
        return self.mesh_spectra or (self.spectrum,)

    @property
    def rollouts(self) -> int:
        """Rollouts requested."""
        return self.config.rollouts

    @property
    def total_steps(self) -> int:
        """Steps of all rollouts together."""
        return self.config.rollouts * self.n_steps


@dataclasses.dataclass(frozen=True, eq=False)
class GroupResult:
    """What :func:`simulate_group` returns for consecutive rollouts ``first .. first+count-1``.

    Attributes
    ----------
    first, count : int
        The rollout ids covered.
    stats : RolloutStats
        Their time averages and Welch PSDs.
    trace : ndarray, shape (nt, ndof)
        Response of rollout 0 after the transient (empty unless ``first == 0``).
    contact_loss : ndarray, shape (count,) or None
        Share of kept samples with ``J . x + e <= 0`` (loaded runs only).
    acceleration_rad_s2 : ndarray, shape (count,) or None
        Mean ``theta_m`` acceleration over the kept window (loaded runs only).
    wall_s : float
        Wall time of the group where it ran [s].
    control_variance, control_expected : ndarray, shape (count, ndof) or None
        Loaded runs with a control variate: the window variance of the exact
        constant-stiffness response to each rollout's error, and its exact conditional
        mean (:func:`gearmj.sim.control_variate.window_control`).
    output_stats : RolloutStats or None
        Statistics of the plan's outputs (columns ``plan.outputs.names``), if any.
    """

    first: int
    count: int
    stats: RolloutStats
    trace: NDArray[np.float64]
    contact_loss: NDArray[np.float64] | None
    acceleration_rad_s2: NDArray[np.float64] | None
    wall_s: float
    control_variance: NDArray[np.float64] | None = None
    control_expected: NDArray[np.float64] | None = None
    output_stats: RolloutStats | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class MonteCarloRun:
    """Raw outcome of an ensemble (see :mod:`gearmj.sim.results` for the user-facing figures).

    Attributes
    ----------
    config : MonteCarloConfig
        The configuration, with ``transient_s`` resolved.
    stats : RolloutStats
        Per-rollout time averages and Welch PSDs of the finished rollouts.
    dofs : tuple of str
        DOF names (Eq. 11 order).
    n_steps : int
        Steps per rollout.
    elapsed_s : float
        Wall time of signal generation, rollouts and statistics [s].
    completed : int
        Rollouts finished (less than requested after an interrupt).
    interrupted : bool
        True when Ctrl-C stopped the run early.
    trace_t_s, trace : ndarray
        Time [s] and response (nt, ndof) of rollout 0 after the transient.
    integrator_bias : IntegratorBias or None
        Predicted relative bias of each DOF's mean square at the run's step (``None`` when
        not predicted, e.g. beyond the stability limit or for a non-PSD excitation).
    forces : tuple of str
        Names of the outputs streamed beside the DOFs (bearing and mesh forces, as
        ``gearmj analytic --json`` names them); empty when there are none.
    force_stats : RolloutStats or None
        Their per-rollout statistics (columns in ``forces`` order) [N, N^2].
    execution : dict or None
        Where the rollouts ran (:meth:`gearmj.sim.runner.Executor.describe`): the
        executor, and the threads (and workers) that ran them.
    """

    config: MonteCarloConfig
    stats: RolloutStats
    dofs: tuple[str, ...]
    n_steps: int
    elapsed_s: float
    completed: int
    interrupted: bool
    trace_t_s: NDArray[np.float64]
    trace: NDArray[np.float64]
    integrator_bias: IntegratorBias | None = dataclasses.field(default=None, kw_only=True)
    forces: tuple[str, ...] = dataclasses.field(default=(), kw_only=True)
    force_stats: RolloutStats | None = dataclasses.field(default=None, kw_only=True)
    execution: dict | None = dataclasses.field(default=None, kw_only=True)

    @property
    def steps_per_second(self) -> float:
        """All simulated rollout steps divided by the ensemble wall time."""
        return self.completed * self.n_steps / self.elapsed_s
