"""The force models of the Monte Carlo kernel, and the per-process compiled-model cache.

:class:`gearmj.sim.plan.ForceModel` names how the mesh force enters a simulation; each has a
strategy class that owns one group's ``MjData``, builds the initial states and advances one
chunk of steps:

* ``LINEAR_ERROR``: ``-(k e + c e') J`` of every mesh in ``qfrc_applied``, ``mujoco.rollout``;
* ``TIME_VARYING``: the loaded model (:func:`compiled_loaded`), each mesh's ``k(t) - k_mean``
  through its own mesh actuator (the pair's MJCF has one; a train's loaded model gets one per
  mesh, :func:`compiled_loaded_train`) plus torques and error forces in ``qfrc_applied``
  (:mod:`gearmj.sim.loadedmeshes`), ``mujoco.rollout``; the stiffness of a step is its exact
  mean over the step (:func:`gearmj.sim.periodicbias.step_average`);
* ``BACKLASH``: the piecewise mesh through ``mjcb_passive`` and ``mj_step``
  (:mod:`gearmj.sim.backlash`).  The callback is global to the process, so such groups take a
  process-wide lock: threads of one process run them one after another, and only separate
  processes (Dask workers) run them in parallel.

:func:`gearmj.sim.kernel.simulate_group` picks the strategy from the plan (``STRATEGIES``).
The cache (:func:`compiled_model`, :func:`compiled_train`, :func:`compiled_loaded_train`, and
:func:`compiled_linear` and :func:`compiled_loaded` for either description of a plan) compiles a plan's model once
per process, on whichever worker runs its groups.
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections.abc import Iterator

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout
from numpy.typing import NDArray

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import Train
from gearmj.analytic.lti.system import LinearSystem

from gearmj.model.extract import extract_system
from gearmj.model.spec import TrainModel, build_train_model, extract_train_system, train_spec
from gearmj.model.template import MESH_TENDON, GearModel, Integrator, build_model
from gearmj.sim.meshforces import error_qfrc
from gearmj.sim.periodicbias import step_average
from gearmj.sim.plan import EnsemblePlan, ForceModel

__all__ = ["STRATEGIES", "compiled_model", "compiled_train", "compiled_linear", "compiled_loaded_train",
           "compiled_loaded", "control_array", "STIFFNESS_ACTUATOR_SUFFIX", "ACTUATOR", "CONTROL_SPEC"]

#: the pair's MJCF actuator that carries ``k(t) - k_mean`` on the mesh tendon
ACTUATOR = "mesh_stiffness_variation"
#: a loaded rollout's per-step control: ``[ctrl (nu), qfrc_applied (nv)]``, in this bit order
CONTROL_SPEC = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED

#: a train's loaded model drives mesh ``M``'s stiffness variation through actuator
#: ``M + STIFFNESS_ACTUATOR_SUFFIX``
STIFFNESS_ACTUATOR_SUFFIX = "_stiffness_variation"

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
#: serialises the groups that install the process-global ``mjcb_passive``
_PASSIVE_LOCK = threading.Lock()


@functools.lru_cache(maxsize=8)
def compiled_model(params: GearParams, timestep_s: float, integrator: Integrator,
                   passive_mesh: bool) -> tuple[GearModel, LinearSystem]:
    """The compiled model and its extracted matrices, cached per process.

    With ``passive_mesh`` the mesh tendon's stiffness and damping are zeroed (the backlash
    force replaces them); the matrices are those of the linear mesh either way.  Callers
    must not modify the returned objects.
    """
    gm = build_model(params, timestep_s=timestep_s, integrator=integrator)
    system = extract_system(gm)
    if passive_mesh:
        tid = mujoco.mj_name2id(gm.model, mujoco.mjtObj.mjOBJ_TENDON, MESH_TENDON)
        gm.model.tendon_stiffness[tid] = 0.0
        gm.model.tendon_damping[tid] = 0.0
    return gm, system


@functools.lru_cache(maxsize=8)
def compiled_train(train: Train, timestep_s: float,
                   integrator: Integrator) -> tuple[TrainModel, LinearSystem]:
    """The compiled train and its extracted matrices, cached per process (read-only)."""
    tm = build_train_model(train, timestep_s=timestep_s, integrator=integrator)
    return tm, extract_train_system(tm)


@functools.lru_cache(maxsize=8)
def compiled_loaded_train(train: Train, timestep_s: float, integrator: Integrator,
                          passive_mesh: bool) -> tuple[TrainModel, LinearSystem]:
    """A train's model for loaded runs, with its extracted matrices, cached per process.

    The train's model (:func:`gearmj.model.spec.train_spec`) plus, on each mesh tendon, an
    affine actuator of gain ``-length`` (``mesh`` + :data:`STIFFNESS_ACTUATOR_SUFFIX`): a
    control ``dk`` adds the spring force ``-dk delta`` inside every integrator stage, as the
    pair's MJCF actuator does.  With ``passive_mesh`` every mesh tendon's stiffness and
    damping are zeroed (the backlash force replaces them).  The matrices are those of the
    linear model (:func:`compiled_train`).  Read-only.
    """
    spec = train_spec(train, timestep_s=timestep_s, integrator=integrator)
    for me in train.meshes:
        a = spec.add_actuator(name=me.name + STIFFNESS_ACTUATOR_SUFFIX, target=me.name,
                              trntype=mujoco.mjtTrn.mjTRN_TENDON)
        a.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
        a.gainprm[:3] = [0.0, -1.0, 0.0]
        a.biastype = mujoco.mjtBias.mjBIAS_NONE
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    model = spec.compile()
    if passive_mesh:
        for me in train.meshes:
            tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, me.name)
            model.tendon_stiffness[tid] = 0.0
            model.tendon_damping[tid] = 0.0
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, d) for d in train.dofs]
    tm = TrainModel(train, model, train.dofs, np.asarray([model.jnt_qposadr[j] for j in ids]),
                    np.asarray([model.jnt_dofadr[j] for j in ids]))
    return tm, compiled_train(train, timestep_s, integrator)[1]


def compiled_linear(description: Train | GearParams, timestep_s: float, integrator: Integrator
                    ) -> tuple[GearModel | TrainModel, LinearSystem]:
    """The linear model of a description and its matrices, cached per process (read-only).

    A train's model is :func:`compiled_train`; the packaged pair's is its MJCF
    (:func:`compiled_model` with its mesh tendon intact).  The one place the linear-error
    kernel tells the two descriptions apart.
    """
    if isinstance(description, Train):
        return compiled_train(description, timestep_s, integrator)
    return compiled_model(description, timestep_s, integrator, False)


def compiled_loaded(description: Train | GearParams, timestep_s: float,
                    integrator: Integrator, passive_mesh: bool
                    ) -> tuple[GearModel | TrainModel, LinearSystem, tuple[str, ...]]:
    """The loaded model of a description, its matrices and each mesh's stiffness actuator.

    A train's model is :func:`compiled_loaded_train`; the packaged pair's is its MJCF
    (:func:`compiled_model`, whose actuator :data:`ACTUATOR` drives its one mesh).  Either
    way mesh ``m`` of the system (``system.mesh_names`` order) takes its ``k_m(t) - k_mean_m``
    through actuator ``names[m]``.  Cached per process, read-only.
    """
    if isinstance(description, Train):
        gm, system = compiled_loaded_train(description, timestep_s, integrator, passive_mesh)
        return gm, system, tuple(m.name + STIFFNESS_ACTUATOR_SUFFIX for m in description.meshes)
    gm, system = compiled_model(description, timestep_s, integrator, passive_mesh)
    return gm, system, (ACTUATOR,)


def control_array(model: mujoco.MjModel, actuator, dk: NDArray, qfrc: NDArray) -> NDArray:
    """Rollout controls (R, n, nu + nv) for ``CONTROL_SPEC``: ``[ctrl, qfrc_applied]`` per step.

    ``dk`` (n,) goes to actuator ``actuator``; ``qfrc`` (R, n, nv) is ``qfrc_applied``.
    """
    R, n, nv = qfrc.shape
    out = np.zeros((R, n, model.nu + nv))
    out[:, :, actuator] = dk  # one actuator (n,), or a list of them with dk (n, nmesh)
    out[:, :, model.nu:] = qfrc
    return out


class _Strategy:
    """Per-group force strategy: MjData, initial states and one chunk of steps."""

    def __init__(self, plan: EnsemblePlan, threads: int) -> None:
        self.plan = plan
        self.gm, self.system = self._compile(plan)
        m = self.gm.model
        #: every mesh's direction in MuJoCo's dof order, (nmesh, nv)
        self.Js_mj = np.zeros((self.system.n_mesh, m.nv))
        self.Js_mj[:, self.gm.qvel_index] = self.system.mesh_J
        self.datas = [mujoco.MjData(m) for _ in range(threads)]

    def _compile(self, plan: EnsemblePlan):
        cfg = plan.config
        return compiled_linear(plan.description, cfg.timestep_s, cfg.integrator)

    def base_state(self) -> NDArray:
        m = self.gm.model
        d0 = mujoco.MjData(m)
        if self.plan.loaded is not None:
            d0.qpos[self.gm.qpos_index] = self.plan.loaded.static_deflection
        else:
            mujoco.mj_forward(m, d0)
        s0 = np.zeros(mujoco.mj_stateSize(m, _STATE))
        mujoco.mj_getState(m, d0, s0, _STATE)
        return s0

    def scope(self) -> contextlib.AbstractContextManager:
        return contextlib.nullcontext()

    def advance(self, state: NDArray, c0: int, e: NDArray, ed: NDArray) -> NDArray:
        """States after each of the ``e.shape[1] - 1`` steps from sample ``c0``."""
        raise NotImplementedError  # pragma: no cover


class _LinearError(_Strategy):
    def advance(self, state, c0, e, ed):
        n = e.shape[1] - 1
        # e, ed: (R, n + 1, nmesh), or (R, n + 1) for one mesh; every mesh's force summed
        ctrl = error_qfrc(self.system, self.gm.qvel_index, self.gm.model.nv, e[:, :n],
                          ed[:, :n])
        out, _ = mj_rollout.rollout(self.gm.model, self.datas, state, ctrl,
                                    control_spec=mujoco.mjtState.mjSTATE_QFRC_APPLIED)
        return out


class _TimeVarying(_Strategy):
    """Every mesh's ``k_m(t) - k_mean_m`` through its actuator, the load and the error forces
    in ``qfrc_applied`` (any model: :func:`compiled_loaded`)."""

    def __init__(self, plan: EnsemblePlan, threads: int) -> None:
        super().__init__(plan, threads)
        m = self.gm.model
        self.acts = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
                     for a in self.actuators]
        if min(self.acts) < 0:
            raise KeyError(f"actuators {self.actuators!r} missing from the model")
        self.F_mj = np.zeros(m.nv)
        self.F_mj[self.gm.qvel_index] = plan.loaded.static_force
        self.k_mean = self.system.mesh_k.copy()
        self.c_t = self.system.mesh_c.copy()

    def _compile(self, plan: EnsemblePlan):
        cfg = plan.config
        gm, system, self.actuators = compiled_loaded(plan.description, cfg.timestep_s,
                                                     cfg.integrator,
                                                     plan.force is ForceModel.BACKLASH)
        return gm, system

    def k_step(self, c0: int, n: int) -> NDArray:
        """The stiffness held over steps ``c0 .. c0 + n - 1``, (n, nmesh): each mesh's exact
        mean over each step (a switch inside a step weighs in by the share of the step on
        each side)."""
        ls, dt = self.plan.loaded, self.plan.config.timestep_s
        t = (c0 + np.arange(n)) * dt
        return np.stack([step_average(s, t, dt, f) for s, f in
                         zip(ls.stiffness, ls.mesh_frequencies_hz)], axis=1)

    def advance(self, state, c0, e, ed):
        n = e.shape[1] - 1
        k_step = self.k_step(c0, n)
        # e, ed: (R, n + 1, nmesh) (one mesh: (R, n + 1))
        ee = e[:, :n] if e.ndim == 3 else e[:, :n, None]
        eed = ed[:, :n] if ed.ndim == 3 else ed[:, :n, None]
        f_err = -(k_step * ee + self.c_t * eed)  # (R, n, nmesh)
        ctrl = control_array(self.gm.model, self.acts, k_step - self.k_mean,
                             self.F_mj + f_err @ self.Js_mj)
        out, _ = mj_rollout.rollout(self.gm.model, self.datas, state, ctrl,
                                    control_spec=CONTROL_SPEC)
        return out


class _Backlash(_TimeVarying):
    """Every mesh's piecewise force through ``mjcb_passive`` (:class:`gearmj.sim.backlash.BacklashMeshes`)."""

    def __init__(self, plan: EnsemblePlan, threads: int) -> None:
        super().__init__(plan, 1)  # one MjData: the callback recognises it
        self.datas[0].qfrc_applied[:] = self.F_mj
        self.mesh = None

    @contextlib.contextmanager
    def scope(self) -> Iterator[None]:
        from gearmj.sim.backlash import BacklashMeshes, passive_callback

        d, ls = self.datas[0], self.plan.loaded
        with _PASSIVE_LOCK, passive_callback(
                lambda prev: BacklashMeshes(d, self.Js_mj, ls.backlash_m, self.c_t, prev)
        ) as mesh:
            self.mesh = mesh
            try:
                yield
            finally:
                self.mesh = None

    def advance(self, state, c0, e, ed):
        from gearmj.sim.backlash import step_chunk

        n = e.shape[1] - 1
        if e.ndim == 2:  # one mesh
            e, ed = e[..., None], ed[..., None]
        return step_chunk(self.gm.model, self.datas[0], self.mesh, state, self.k_step(c0, n),
                          e, ed)


#: the strategy class of each force model
STRATEGIES: dict[ForceModel, type[_Strategy]] = {
    ForceModel.LINEAR_ERROR: _LinearError, ForceModel.TIME_VARYING: _TimeVarying,
    ForceModel.BACKLASH: _Backlash}
