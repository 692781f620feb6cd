"""An MJCF or URDF file as a case: the model MuJoCo compiles from it, as a spatial harness Model.

``model_file_case(path)`` reads the file with MuJoCo's own compiler (``mujoco.MjModel.from_xml_path``
reads MJCF and URDF) and describes the compiled model to the generator:

* the body tree: each body's frame from its parent's by ``body_pos`` and ``body_quat``, then its
  joints in order, as MuJoCo's ``mj_kinematics`` applies them: a hinge turns the frame about the
  anchor ``jnt_pos`` and the axis ``jnt_axis`` (body axes) by ``q - qpos0``, a slide moves it along
  ``jnt_axis`` by ``q - qpos0``;
* each body with mass: its mass centre ``body_ipos``, its inertia tensor in body axes
  ``R(body_iquat) diag(body_inertia) R(body_iquat)^T`` (a ``fullinertia`` of the file), its mass;
* per joint: ``stiffness`` as a spring on ``q - qpos_spring`` (``springref``), ``damping`` as a
  viscous damper on ``q``, ``armature`` as the rotor term ``1/2 a q'^2`` of ``T`` (a body
  ``armature_<joint>`` without geometry that moves with ``q`` alone);
* gravity ``opt.gravity``, which must point along ``-z``.

The coordinates are the joints', named after them (``joint<k>`` if unnamed), in joint order: a hinge
``NAME`` [rad], a slide ``NAME`` [m], a ball joint three angles ``NAME_rz, NAME_ry, NAME_rx`` [rad]
with ``R = rot_z rot_y rot_x`` (its quaternion converted, its angular velocity converted to their
rates; refused within 2.6 deg of ``NAME_ry = +-90 deg``), a free joint its position
``NAME_x, NAME_y, NAME_z`` [m] (ground axes) and three angles as a ball's.  The initial state is the first keyframe (``qpos``, ``qvel``), else
``qpos0`` at rest; every joint's initial value is a parameter (``--set NAME=VALUE``), and
``NAME_dot`` its rate.  What the harness's equations do not represent is refused before any work
with one line naming it: a free joint on a moving body, damping, stiffness or armature on ball and
free joints, actuators, tendons, equality constraints, joint
limits, friction loss, contacts that are enabled, fluid forces, plugins, gravity compensation,
polynomial stiffness or damping.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..case_base import Case
from ..errors import InputError
from ..tree import Fixed, Prismatic, Revolute, Spherical, Tree

#: file endings taken as MuJoCo model files where a case is named
SUFFIXES = (".xml", ".mjcf", ".urdf")
#: mjtJoint
FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3


def _mujoco():
    try:
        import mujoco
    except ModuleNotFoundError:
        raise InputError("an MJCF/URDF case needs MuJoCo: pip install mujoco (the harness's test "
                         "extra installs it)") from None
    return mujoco


def quat_matrix(q) -> np.ndarray:
    """The rotation matrix of the unit quaternion ``(w, x, y, z)`` (MuJoCo's order)."""
    w, x, y, z = (float(c) for c in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def zyx_angles(R) -> tuple[float, float, float]:
    """``(a, b, c)`` with ``R = rot_z(a) rot_y(b) rot_x(c)`` (numbers; ``|b| < 90 deg``)."""
    R = np.asarray(R, float)
    b = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    return math.atan2(R[1, 0], R[0, 0]), b, math.atan2(R[2, 1], R[2, 2])


def zyx_rates(angles, w) -> tuple[float, float, float]:
    """``(a', b', c')`` of ``R = rot_z(a) rot_y(b) rot_x(c)`` from the angular velocity ``w`` in the
    rotated (body) axes, MuJoCo's ``qvel`` of a ball joint:
    ``w = (c' - a' sin b, b' cos c + a' cos b sin c, -b' sin c + a' cos b cos c)``."""
    _, b, c = angles
    wx, wy, wz = (float(x) for x in w)
    ad = (math.sin(c) * wy + math.cos(c) * wz) / math.cos(b)
    return ad, math.cos(c) * wy - math.sin(c) * wz, wx + math.sin(b) * ad


#: the three angles are refused at the initial state when |cos b| is below this (b within 2.6 deg
#: of +-90 deg: the rates of a and c are then no longer determined by the angular velocity)
ZYX_SINGULAR = 0.045


def _name(mujoco, m, kind, k, default):
    nm = mujoco.mj_id2name(m, kind, k) or default
    return re.sub(r"\W", "_", nm)


#: the parts of a model file that ``--set ignore=KIND,...`` may leave out (the run's summary then
#: says so); the others cannot be left out
IGNORABLE = ("actuators", "tendons", "equality", "limits", "frictionloss", "contacts", "fluid",
             "gravcomp")


def refusals(mujoco, m) -> list[tuple[str, str]]:
    """What the compiled model ``m`` has that the harness's equations do not represent, as
    ``(kind, text)``; the kinds of :data:`IGNORABLE` may be left out on request."""
    out = []
    names = lambda kind, ids: ", ".join(_name(mujoco, m, kind, k, f"#{k}") for k in ids)  # noqa: E731
    J = mujoco.mjtObj.mjOBJ_JOINT
    free = [k for k in range(m.njnt) if m.jnt_type[k] == FREE and m.body_parentid[m.jnt_bodyid[k]]]
    if free:
        out.append(("free", f"free joints on a moving body ({names(J, free)}): only a child of "
                            f"the world may have one"))
    for count, kind, what in ((m.nu, "actuators", "actuators"), (m.ntendon, "tendons", "tendons"),
                              (m.neq, "equality", "equality constraints"),
                              (getattr(m, "nplugin", 0), "plugins", "plugins")):
        if count:
            out.append((kind, f"{count} {what}"))
    lim = [k for k in range(m.njnt) if m.jnt_limited[k]]
    if lim:
        out.append(("limits", f"joint limits ({names(J, lim)})"))
    fl = [int(m.dof_jntid[k]) for k in range(m.nv) if m.dof_frictionloss[k] > 0]
    if fl:
        out.append(("frictionloss", f"friction loss ({names(J, fl)})"))
    for field, what in (("dof_dampingpoly", "polynomial damping"),
                        ("jnt_stiffnesspoly", "polynomial stiffness")):
        arr = getattr(m, field, None)
        if arr is not None and np.any(np.asarray(arr) != 0):
            out.append(("poly", what))
    if np.any(np.asarray(m.body_gravcomp) != 0):
        out.append(("gravcomp", "gravity compensation (gravcomp)"))
    if m.opt.density > 0 or m.opt.viscosity > 0:
        out.append(("fluid", f"fluid forces (density {m.opt.density:g}, viscosity "
                              f"{m.opt.viscosity:g})"))
    contact_on = not (m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT))
    colliding = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
    if contact_on and len({int(m.geom_bodyid[g]) for g in colliding}) > 1:
        out.append(("contacts", "enabled contacts (set contype=0 conaffinity=0 on the geoms, or "
                                "<option><flag contact=\"disable\"/></option>)"))
    gx, gy, gz = (float(c) for c in m.opt.gravity)
    if gx != 0 or gy != 0 or gz > 0:
        out.append(("gravity", f"gravity {m.opt.gravity.tolist()} not along -z"))
    return out


def compile_file(path: str):
    """``(mujoco, mjModel)`` of the file, or InputError with MuJoCo's first line."""
    mujoco = _mujoco()
    p = Path(path).expanduser()
    if not p.is_file():
        raise InputError(f"no file {path} (relative to {Path.cwd()})")
    try:
        m = mujoco.MjModel.from_xml_path(str(p))
    except Exception as exc:  # noqa: BLE001  (MuJoCo raises ValueError with the compiler's text)
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{path}: MuJoCo cannot compile it: {first}") from None
    return mujoco, m


def ignored_kinds(ignore: str) -> list[str]:
    """The kinds named by the parameter ``ignore`` (a comma list)."""
    return [k.strip() for k in str(ignore or "").split(",") if k.strip()]


def refused(path: str, found: list, ignore: str = "") -> list[str]:
    """The texts of ``found`` (:func:`refusals`) that ``ignore`` (a comma list of kinds) does not
    leave out; InputError for an unknown kind or one that cannot be left out."""
    kinds = ignored_kinds(ignore)
    for k in kinds:
        if k not in IGNORABLE:
            raise InputError(f"{path}: ignore={k!r}: the parts that can be left out are "
                             f"{', '.join(IGNORABLE)}")
    return [text for kind, text in found if kind not in kinds]


class ModelFileCase(Case):
    """A case over an MJCF/URDF file (see the module docstring).  Subclass it to give laws to
    masses and inertias (:meth:`body_mass`, :meth:`body_inertia`, docs/engines.md)."""

    h = 1e-3
    t_end = 2.0

    def __init__(self, path: str):
        self.path = str(path)
        mujoco, m = compile_file(self.path)
        self.mj = m
        J = mujoco.mjtObj.mjOBJ_JOINT
        B = mujoco.mjtObj.mjOBJ_BODY
        self.joint_names = [_name(mujoco, m, J, k, f"joint{k}") for k in range(m.njnt)]
        self.body_names = [_name(mujoco, m, B, k, f"body{k}") for k in range(m.nbody)]
        if len(set(self.joint_names)) != len(self.joint_names):
            raise InputError(f"{path}: two joints have the same name; name each joint")
        self.name = Path(path).stem
        self.description = f"MuJoCo model {Path(path).name}: {m.nbody - 1} bodies, {m.njnt} joints"
        qpos, qvel = (np.array(m.key_qpos[0]), np.array(m.key_qvel[0])) if m.nkey else \
            (np.array(m.qpos0), np.zeros(m.nv))
        self.params = {"t_end": self.t_end, "mass_flow": "paper"}
        self.param_info = {"t_end": ("s", "end time of the run"),
                           "mass_flow": ("", "paper | comoving: the law of a body whose mass or "
                                             "inertia a subclass makes time-dependent")}
        self.choices = {"mass_flow": ("paper", "comoving")}
        self.found = refusals(mujoco, m)
        self.params["ignore"] = ""
        self.param_info["ignore"] = ("", "comma list of parts of the file to leave out of the "
                                         f"equations (of {', '.join(IGNORABLE)}); the run's "
                                         f"summary says so")
        bad = refused(self.path, [f for f in self.found if f[0] not in IGNORABLE])
        if bad:
            raise InputError(f"{path}: the harness cannot represent {'; '.join(bad)}")
        #: per joint: its coordinates' names, units
        self.coordinates = []
        q0, v0 = self.state(qpos, qvel, path)
        for j, nm in enumerate(self.joint_names):
            self.coordinates.append(joint_coordinates(int(m.jnt_type[j]), nm))
        self.names = [c for cs in self.coordinates for c, _ in cs]
        #: the angles read from a quaternion by atan2 (wrapped to (-pi, pi]; a run unwraps them)
        self.wrapped = {f"{nm}_r{a}" for j, nm in enumerate(self.joint_names)
                        if m.jnt_type[j] in (BALL, FREE) for a in "zx"}
        units = [u for cs in self.coordinates for _, u in cs]
        for c, u, x, v in zip(self.names, units, q0, v0):
            self.params[c] = float(x)
            self.params[c + "_dot"] = float(v)
            self.param_info[c] = (u, f"initial value of coordinate {c}")
            self.param_info[c + "_dot"] = (u + "/s", f"initial rate of coordinate {c}")
        self.state_params = tuple(k for k in self.params if k not in ("mass_flow", "ignore"))

    def check_params(self, p):
        bad = refused(self.path, self.found, p["ignore"])
        if bad:
            raise InputError(f"{self.path}: the harness cannot represent {'; '.join(bad)} "
                             f"(--set ignore=KIND,... leaves it out: {', '.join(IGNORABLE)})")

    def state(self, qpos, qvel, where="state"):
        """MuJoCo's ``(qpos, qvel)`` as the harness's ``(q, q')``: hinge and slide as they are; a
        ball's quaternion as the angles ``rz, ry, rx`` (``R = rot_z rot_y rot_x``) and its angular
        velocity (body axes) as their rates; a free joint's position and linear velocity (ground
        axes) then its rotation as a ball's.  Refused (InputError) within 2.6 deg of the angles'
        singularity ``ry = +-90 deg``."""
        m = self.mj
        q, v = [], []
        for j in range(m.njnt):
            a, d, typ = int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j]), int(m.jnt_type[j])
            if typ in (HINGE, SLIDE):
                q.append(float(qpos[a]))
                v.append(float(qvel[d]))
                continue
            if typ == FREE:
                q += [float(x) for x in qpos[a:a + 3]]
                v += [float(x) for x in qvel[d:d + 3]]
                a, d = a + 3, d + 3
            R = quat_matrix(np.asarray(qpos[a:a + 4]) / np.linalg.norm(qpos[a:a + 4]))
            ang = zyx_angles(R)
            if abs(math.cos(ang[1])) < ZYX_SINGULAR:
                raise InputError(f"{where}: joint {self.joint_names[j]}'s rotation is {math.degrees(ang[1]):.1f} "
                                 f"deg about y, within 2.6 deg of the singularity of its angles "
                                 f"rz, ry, rx (ry = +-90 deg): turn the model's frame")
            q += list(ang)
            v += list(zyx_rates(ang, qvel[d:d + 3]))
        return np.array(q), np.array(v)

    # -- the parts a subclass may make time-dependent -------------------------------------------
    def body_mass(self, k: int, p: dict):
        """Mass [kg] of body ``k`` (a number, or a TimeLaw for variable mass)."""
        return float(self.mj.body_mass[k])

    def body_inertia(self, k: int, p: dict):
        """Inertia tensor [kg m^2] of body ``k`` about its mass centre in body axes (3x3: numbers,
        or TimeLaws for a time-varying tensor)."""
        Ri = quat_matrix(self.mj.body_iquat[k])
        return Ri @ np.diag(self.mj.body_inertia[k]) @ Ri.T

    # -- the model --------------------------------------------------------------------------------
    def build_tree(self, p):
        """The joint tree of the file (the module docstring): a MuJoCo body with several joints is
        a chain of massless frames, one per joint, the last one carrying the body's mass."""
        m = self.mj
        tree = Tree(self.name, g=-float(m.opt.gravity[2]), mass_flow=p["mass_flow"])
        left = [text for kind, text in self.found if kind in ignored_kinds(p["ignore"])]
        if left:
            tree.notes.append(f"left out of the equations (ignore={p['ignore']}): {'; '.join(left)}")
        last = {0: None}
        for b in range(1, m.nbody):
            parent = last[int(m.body_parentid[b])]
            R0 = quat_matrix(m.body_quat[b])
            r0 = np.array(m.body_pos[b], float)
            joints = list(range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])) or [None]
            name = self.body_names[b]
            for k, j in enumerate(joints):
                end = k == len(joints) - 1
                stem = name if end else f"{name}_frame{k}"
                if j is not None and m.jnt_type[j] == FREE:
                    parent = self._free_joint(tree, j, parent, stem)
                    R0, r0 = np.eye(3), np.zeros(3)
                    joint, coord = Spherical(), self.joint_names[j]
                else:
                    joint, coord = _tree_joint(m, j), (self.joint_names[j] if j is not None else None)
                mass, inertia, com = 0.0, 0.0, (0.0, 0.0, 0.0)
                if end and float(m.body_mass[b]) != 0.0:
                    mass, inertia, com = self.body_mass(b, p), self.body_inertia(b, p), tuple(m.body_ipos[b])
                tree.add_body(stem, parent, joint, offset=r0, rotation=R0, mass=mass, com=com,
                              inertia=_tree_tensor(inertia), coordinate=coord)
                parent, R0, r0 = stem, np.eye(3), np.zeros(3)
            last[b] = parent
        for j, nm in enumerate(self.joint_names):
            d, a = float(m.dof_damping[m.jnt_dofadr[j]]), float(m.dof_armature[m.jnt_dofadr[j]])
            k = float(m.jnt_stiffness[j])
            if m.jnt_type[j] in (BALL, FREE) and (d or a or k):
                raise InputError(f"{self.path}: joint {nm}: damping, armature and stiffness of "
                                 f"ball and free joints are not represented")
            if k or d:
                tree.add_joint_spring(nm, k, float(m.qpos_spring[m.jnt_qposadr[j]]), damping=d)
            if a:
                tree.add_armature(nm, a)
        return tree

    def _free_joint(self, tree, j, parent, stem) -> str:
        """A free joint's position (ground axes) as three slides from the ground; returns the last."""
        nm = self.joint_names[j]
        for a, axis in zip("xyz", np.eye(3)):
            tree.add_body(f"{stem}_slide_{a}", parent, Prismatic(tuple(axis)), coordinate=f"{nm}_{a}")
            parent = f"{stem}_slide_{a}"
        return parent

    def initial_state(self, problem, p):
        return [p[c] for c in self.names], [p[c + "_dot"] for c in self.names]

    def default_t_end(self, p):
        return float(p["t_end"])


def joint_coordinates(typ: int, name: str) -> list:
    """``[(coordinate, unit), ...]`` of a joint: hinge ``name`` [rad], slide ``name`` [m], ball
    ``name_rz, name_ry, name_rx`` [rad], free ``name_x, name_y, name_z`` [m] and its angles."""
    angles = [(f"{name}_r{a}", "rad") for a in "zyx"]
    if typ == HINGE:
        return [(name, "rad")]
    if typ == SLIDE:
        return [(name, "m")]
    if typ == BALL:
        return angles
    return [(f"{name}_{a}", "m") for a in "xyz"] + angles


def _tree_joint(m, j):
    """The :mod:`harness.tree` joint of MuJoCo joint ``j`` (None: a welded body): a hinge about its
    anchor by ``q - qpos0``, a slide along its axis by ``q - qpos0``, a ball's three angles."""
    if j is None:
        return Fixed()
    typ = int(m.jnt_type[j])
    if typ == HINGE:
        return Revolute(tuple(m.jnt_axis[j]), tuple(m.jnt_pos[j]), float(m.qpos0[m.jnt_qposadr[j]]))
    if typ == SLIDE:
        return Prismatic(tuple(m.jnt_axis[j]), float(m.qpos0[m.jnt_qposadr[j]]))
    return Spherical(tuple(m.jnt_pos[j]))   # ball: qpos is the rotation itself


def _tree_tensor(inertia):
    """A 3x3 tensor of numbers (symmetrised) or laws, or 0, as :meth:`Tree.add_body` takes it."""
    if isinstance(inertia, (int, float)) and inertia == 0:
        return 0.0
    arr = np.asarray(inertia, dtype=object)
    if arr.shape != (3, 3):
        raise InputError(f"a body's inertia must be 3x3, got shape {arr.shape}")
    if all(isinstance(c, (int, float, np.floating)) for c in arr.ravel()):
        a = np.asarray(arr, float)
        return (0.5 * (a + a.T)).tolist()
    return arr.tolist()


def is_model_file(spec: str) -> bool:
    return isinstance(spec, str) and spec.lower().endswith(SUFFIXES)


def model_file_case(path: str) -> ModelFileCase:
    return ModelFileCase(path)


