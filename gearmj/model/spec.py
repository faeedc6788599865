"""MuJoCo model of a gear train generated from its description with ``mujoco.MjSpec``.

For a :class:`gearmj.analytic.description.schema.Train` the generated MJCF has

* one body per gear and per inertia, named as in the description, each with an explicit
  inertial (mass and polar moment; an inertia's mass is 1 kg and never enters, it has no
  translation);
* a hinge ``theta_<name>`` on every body (axis x) and a slide ``y_<name>`` on every gear
  (axis y, the line of action), carrying the bearing stiffness and damping;
* one fixed tendon per shaft, ``shaft_<i>`` = ``theta_a - theta_b``, and one per mesh,
  ``mesh_<i>`` = ``y_a - y_b + R_a theta_a - R_b theta_b`` (Eq. 9), with the element's
  stiffness and damping and spring length 0;
* the options and flags of the bundled ``gear_pair.xml`` (timestep, integrator, gravity off,
  constraint stages disabled), read from that file so there is one place that sets them;
* display-only cylinders (no contact, no mass) so that ``python -m mujoco.viewer --mjcf
  model.xml`` shows the layout: shafts run along x, a mesh puts its driven gear one centre
  distance ``R_a + R_b`` away along y.

The matrices extracted from it are held equal to :func:`gearmj.analytic.lti.assembly.train_system`
(the numpy assembly) by the tests.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.system import LinearSystem
from gearmj.analytic.description.schema import Train

from gearmj.model.extract import linear_system
from gearmj.model.template import Integrator, mjcf_path

__all__ = ["TrainModel", "train_spec", "build_train_model", "train_mjcf", "extract_train_system"]

_SHAFT_STEP_M = 0.15
_HALF_WIDTH_M = 0.01
#: rotates a cylinder's z axis onto the hinge axis x
_ALONG_X = [math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]


@dataclasses.dataclass(frozen=True, eq=False)
class TrainModel:
    """A compiled train model and the description it was built from.

    Attributes
    ----------
    train : Train
        The validated description.
    model : mujoco.MjModel
        The compiled model; treat it as read-only.
    dofs : tuple of str
        DOF names in the model's order (:attr:`Train.dofs`).
    qpos_index, qvel_index : ndarray of int, shape (n,)
        Addresses of ``dofs`` in ``qpos`` and ``qvel``, found by joint name.
    """

    train: Train
    model: mujoco.MjModel
    dofs: tuple[str, ...]
    qpos_index: np.ndarray
    qvel_index: np.ndarray

    @property
    def timestep_s(self) -> float:
        """The model's ``opt.timestep`` [s]."""
        return float(self.model.opt.timestep)


def _layout(train: Train) -> dict[str, np.ndarray]:
    """Positions for display: walk the tree from the first gear."""
    radius = {g.name: g.base_radius_m for g in train.gears}
    links: dict[str, list[tuple[str, np.ndarray]]] = {}
    for sh in train.shafts:
        a, b = sh.ends
        links.setdefault(a, []).append((b, np.array([_SHAFT_STEP_M, 0, 0])))
        links.setdefault(b, []).append((a, np.array([-_SHAFT_STEP_M, 0, 0])))
    for me in train.meshes:
        a, b = me.gears
        d = np.array([0, radius[a] + radius[b], 0])
        links.setdefault(a, []).append((b, d))
        links.setdefault(b, []).append((a, -d))
    first = train.gears[0].name
    pos = {first: np.zeros(3)}
    todo = [first]
    while todo:
        here = todo.pop()
        for other, step in links.get(here, []):
            if other not in pos:
                pos[other] = pos[here] + step
                todo.append(other)
    return pos


def _copy_options(spec: mujoco.MjSpec) -> None:
    base = mujoco.MjSpec.from_file(str(mjcf_path()))
    for name in ("timestep", "integrator", "gravity", "disableflags", "enableflags"):
        setattr(spec.option, name, getattr(base.option, name))
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.compiler.saveinertial = True  # to_xml writes each body's <inertial>


def _body(spec: mujoco.MjSpec, name: str, pos: np.ndarray, mass: float, inertia: float,
          display_radius: float) -> mujoco.MjsBody:
    b = spec.worldbody.add_body(name=name, pos=pos.tolist())
    b.explicitinertial = True
    b.ipos = [0.0, 0.0, 0.0]
    b.iquat = [1.0, 0.0, 0.0, 0.0]
    b.mass = mass
    # only the polar moment (about the hinge axis) enters; the others are set equal to it
    b.inertia = [inertia, inertia, inertia]
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[display_radius, _HALF_WIDTH_M, 0],
               quat=_ALONG_X, contype=0, conaffinity=0, mass=0)
    return b


def train_spec(train: Train, *, timestep_s: float | None = None,
               integrator: Integrator | None = None) -> mujoco.MjSpec:
    """The :class:`mujoco.MjSpec` of ``train`` (see the module docstring), not compiled."""
    spec = mujoco.MjSpec()
    spec.modelname = train.source.rsplit(".", 1)[0] or "gear_train"
    _copy_options(spec)
    if timestep_s is not None:
        spec.option.timestep = timestep_s
    if integrator is not None:
        spec.option.integrator = integrator.mj
    pos = _layout(train)
    for g in train.gears:
        b = _body(spec, g.name, pos[g.name], g.mass_kg, g.inertia_kg_m2, g.base_radius_m)
        y = b.add_joint(name=train.slide(g.name), type=mujoco.mjtJoint.mjJNT_SLIDE,
                        axis=[0, 1, 0])
        y.stiffness[0] = g.bearing_stiffness_n_m
        y.damping[0] = g.bearing_damping_n_s_m
        b.add_joint(name=train.hinge(g.name), type=mujoco.mjtJoint.mjJNT_HINGE, axis=[1, 0, 0])
    for i in train.inertias:
        b = _body(spec, i.name, pos[i.name], 1.0, i.inertia_kg_m2, 0.05)
        b.add_joint(name=train.hinge(i.name), type=mujoco.mjtJoint.mjJNT_HINGE, axis=[1, 0, 0])
    for sh in train.shafts:
        t = spec.add_tendon(name=sh.name)
        t.stiffness[0], t.damping[0] = sh.stiffness_nm_rad, sh.damping_nms_rad
        t.springlength = [0.0, 0.0]
        t.wrap_joint(train.hinge(sh.ends[0]), 1.0)
        t.wrap_joint(train.hinge(sh.ends[1]), -1.0)
    for me in train.meshes:
        a, b = (train.gear(g) for g in me.gears)
        t = spec.add_tendon(name=me.name)
        t.stiffness[0], t.damping[0] = me.stiffness_n_m, me.damping_n_s_m
        t.springlength = [0.0, 0.0]
        for joint, coef in ((train.slide(a.name), 1.0), (train.slide(b.name), -1.0),
                            (train.hinge(a.name), a.base_radius_m),
                            (train.hinge(b.name), -b.base_radius_m)):
            t.wrap_joint(joint, coef)
    return spec


def build_train_model(train: Train, *, timestep_s: float | None = None,
                      integrator: Integrator | None = None) -> TrainModel:
    """Compile the model of ``train``.

    Raises
    ------
    InputError
        When MuJoCo refuses the values (e.g. a mass below its ``mjMINVAL``).
    """
    try:
        model = train_spec(train, timestep_s=timestep_s, integrator=integrator).compile()
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "compile error"
        raise InputError(f"{train.source}: MuJoCo refused the model: {first}") from None
    qpos, qvel = [], []
    for name in train.dofs:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        qpos.append(model.jnt_qposadr[jid])
        qvel.append(model.jnt_dofadr[jid])
    return TrainModel(train, model, train.dofs, np.asarray(qpos), np.asarray(qvel))


def _num(*values: float) -> str:
    return " ".join(repr(float(v)) for v in values)


def _exact(xml: str, train: Train, timestep_s: float) -> str:
    """Rewrite the numbers ``MjSpec.to_xml`` rounds to 6 digits with their exact values."""
    root = ET.fromstring(xml)
    option = root.find("option")
    if option is not None:
        option.set("timestep", _num(timestep_s))
    bodies = {b.get("name"): b for b in root.iter("body")}
    joints = {j.get("name"): j for j in root.iter("joint") if j.get("name")}
    for g in train.gears:
        bodies[g.name].find("inertial").set("mass", _num(g.mass_kg))
        bodies[g.name].find("inertial").set("diaginertia", _num(*[g.inertia_kg_m2] * 3))
        joints[train.slide(g.name)].set("stiffness", _num(g.bearing_stiffness_n_m))
        joints[train.slide(g.name)].set("damping", _num(g.bearing_damping_n_s_m))
    for i in train.inertias:
        bodies[i.name].find("inertial").set("diaginertia", _num(*[i.inertia_kg_m2] * 3))
    tendons = {t.get("name"): t for t in root.iter("fixed")}
    radius = {g.name: g.base_radius_m for g in train.gears}
    for sh in train.shafts:
        tendons[sh.name].set("stiffness", _num(sh.stiffness_nm_rad))
        tendons[sh.name].set("damping", _num(sh.damping_nms_rad))
    for me in train.meshes:
        t = tendons[me.name]
        t.set("stiffness", _num(me.stiffness_n_m))
        t.set("damping", _num(me.damping_n_s_m))
        a, b = me.gears
        for w in t.iter("joint"):
            coef = {train.hinge(a): radius[a], train.hinge(b): -radius[b]}.get(w.get("joint"))
            if coef is not None:
                w.set("coef", _num(coef))
    root.insert(0, ET.Comment(f" generated by gearmj build from {train.source}; DOFs: "
                              f"{', '.join(train.dofs)} "))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def train_mjcf(train: Train) -> str:
    """MJCF text of ``train`` (what ``gearmj build`` writes), every value to full precision.

    ``MjSpec.to_xml`` writes numbers with 6 significant digits; the values that define
    M, C, K and J are written back exactly, so the file compiles to the same matrices as
    :func:`build_train_model` to round-off.
    """
    spec = train_spec(train)
    spec.compile()  # to_xml needs a compiled spec; this also surfaces MuJoCo's own refusals
    return _exact(spec.to_xml(), train, float(spec.option.timestep))


def extract_train_system(tm: TrainModel) -> LinearSystem:
    """M, C, K of the compiled train and one mesh row per mesh tendon, in ``tm.dofs`` order.

    Each mesh's ``k`` and ``c`` are read from its tendon in the compiled model.
    """
    return linear_system(tm.model, tm.dofs, tm.qpos_index, tm.qvel_index,
                         tm.train.mesh_names)
