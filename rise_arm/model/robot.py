"""Loading and preparing fixed-base arm models with Pinocchio.

A robot comes from one of three sources: a model shipped in ``robots/`` (``disc``), a name
of example-robot-data's loaders (:func:`known_robots` lists both) or a URDF file. The prepared
model has a fixed base, its tool joints locked, and a home posture inside its limits.
"""

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._arrays import check_state
from .._names import known_hint
from ..errors import RobotError, notify
from .catalog import known_robots, shipped_robots
from .limits import ROTOR_INERTIA_PER_EFFORT, default_limits, is_prismatic, reconcile_limits, set_armature
from .posture import TORQUE_SHARE, holdable_home, home_posture
from .sources import GeometrySource, read_source
from .tools import (
    TOOL_PATTERNS,
    check_mass_matrix,
    locked_mimics,
    massless_joints,
    reduce_model,
    restrict_configuration,
    tool_joints,
    unique_frame_names,
)

__all__ = [
    "Robot",
    "load_robot",
    "shipped_robots",
    "known_robots",
    "DEFAULT_LOCK_PATTERNS",
    "ROTOR_INERTIA_PER_EFFORT",
]

#: Joints whose name contains one of these are tool joints when an arm carries them; see :func:`tool_joints`.
DEFAULT_LOCK_PATTERNS = TOOL_PATTERNS


@dataclass(eq=False)
class Robot:
    """A fixed-base arm ready for control and simulation.

    Two robots are equal only if they are the same object: a model's arrays have no one truth value.

    Attributes:
        name: Short name, used in titles and file names.
        model: Pinocchio model with a fixed base and locked joints removed.
        visual_model: Visual geometry, for Meshcat (may be None). A robot from :func:`load_robot`
            reads it from its source on first use (see :mod:`rise_arm.model.sources`).
        collision_model: Collision geometry (may be None); read with ``visual_model``. Neither is part of the
            robot's ``repr``, which therefore reads no geometry.
        q_home: Home configuration, shape ``(nq,)``; trajectories move around it.
        locked_joints: Names of the joints fixed at their home value.
        notices: What was changed on the way from the source model, for the user to read.
        source: The URDF path or robot name the model came from.
        urdf: The URDF file the model was read from; None for a model built in Python.
        package_dirs: Folders holding the packages that the URDF's ``package://`` paths name.
        locked_q: Each locked joint's configuration, by name (its entries of the source's ``q0``).
        defaulted: ``{"effort": names, "velocity": names}``: joints whose limit the model left
            out and :func:`rise_arm.model.limits.default_limits` gave.
    """

    name: str
    model: pin.Model
    visual_model: pin.GeometryModel | None = field(repr=False)
    collision_model: pin.GeometryModel | None = field(repr=False)
    q_home: np.ndarray
    locked_joints: tuple[str, ...] = ()
    notices: tuple[str, ...] = ()
    source: str = ""
    urdf: Path | None = None
    package_dirs: tuple[str, ...] = ()
    locked_q: dict[str, np.ndarray] = field(default_factory=dict)
    defaulted: dict = field(default_factory=dict)
    data: pin.Data = field(init=False, repr=False)
    euclidean: bool = field(init=False)

    def __post_init__(self):
        self.data = self.model.createData()
        # Revolute and prismatic joints only: configuration arithmetic is plain arithmetic.
        self.euclidean = all(joint.nq == joint.nv for joint in self.model.joints[1:])
        self.q_home = check_state(self.q_home, self.model.nq, "q_home").copy()
        self.q_home.setflags(write=False)

    def __getattr__(self, name: str):
        # Reached only for a missing attribute: the geometry of a loaded robot, read on first use.
        source = self.__dict__.get("_geometry_source")
        if name in ("visual_model", "collision_model") and source is not None:
            visual, collision, notices = source.load()
            self.__dict__.update(visual_model=visual, collision_model=collision)
            self.notices = tuple(dict.fromkeys((*self.notices, *notices)))
            for notice in notices:
                notify(f"{self.name}: {notice}")
            return self.__dict__[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def defer_geometry(self, source: GeometrySource) -> None:
        """Drop the geometry: read it from ``source`` when ``visual_model`` or ``collision_model`` is next read.

        Its notices (meshes not found, or not reducible) are then added to ``notices`` and issued.
        """
        self.__dict__.pop("visual_model", None)
        self.__dict__.pop("collision_model", None)
        self._geometry_source = source

    @property
    def geometry_loaded(self) -> bool:
        """False while the geometry waits to be read from its source (see :meth:`defer_geometry`)."""
        return "visual_model" in self.__dict__

    def __getstate__(self) -> dict:
        """The robot for pickling; geometry that its source gives again is left out (it is read on use)."""
        state = dict(self.__dict__)
        if "_geometry_source" in state:
            state.pop("visual_model", None)
            state.pop("collision_model", None)
        return state

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        """Name of the joint of each velocity coordinate, length ``nv``."""
        names = [""] * self.nv
        for joint_id in range(1, self.model.njoints):
            joint = self.model.joints[joint_id]
            for k in range(joint.nv):
                names[joint.idx_v + k] = self.model.names[joint_id]
        return names

    @property
    def bounded(self) -> np.ndarray:
        """True for each velocity coordinate whose joint stores its angle directly (nq = nv)."""
        return self.configuration_columns >= 0

    @property
    def configuration_columns(self) -> np.ndarray:
        """For each velocity coordinate, its column of ``q`` where its joint has nq = nv; -1 elsewhere, ``(nv,)``."""
        columns = np.full(self.nv, -1)
        for joint in self.model.joints[1:]:
            if joint.nq == joint.nv:
                columns[joint.idx_v : joint.idx_v + joint.nv] = np.arange(joint.idx_q, joint.idx_q + joint.nq)
        return columns

    def _per_velocity(self, values: np.ndarray, fill: float) -> np.ndarray:
        columns = self.configuration_columns
        return np.where(columns >= 0, np.asarray(values, dtype=float)[np.maximum(columns, 0)], fill)

    @property
    def prismatic(self) -> np.ndarray:
        """True for each velocity coordinate of a prismatic joint: metres, m/s and newtons, not rad and N·m."""
        mask = np.zeros(self.nv, dtype=bool)
        for joint in self.model.joints[1:]:
            mask[joint.idx_v : joint.idx_v + joint.nv] = is_prismatic(joint)
        return mask

    @property
    def units(self) -> dict[str, tuple[str, ...]]:
        """Unit of position, velocity and effort per velocity coordinate, by joint type."""
        linear = self.prismatic
        return {
            "position": tuple("m" if p else "rad" for p in linear),
            "velocity": tuple("m/s" if p else "rad/s" for p in linear),
            "effort": tuple("N" if p else "N·m" for p in linear),
        }

    def joint_angles(self, q: np.ndarray) -> np.ndarray:
        """Angle of each bounded joint [rad]; 0 for joints without a stored angle."""
        return self._per_velocity(np.asarray(q), 0.0)

    @property
    def lower_limit(self) -> np.ndarray:
        """Lower position limit per velocity coordinate [rad]; -inf where there is none."""
        lower = self._per_velocity(self.model.lowerPositionLimit, -np.inf)
        return np.where(self._has_range(), lower, -np.inf)

    @property
    def upper_limit(self) -> np.ndarray:
        """Upper position limit per velocity coordinate [rad]; +inf where there is none."""
        upper = self._per_velocity(self.model.upperPositionLimit, np.inf)
        return np.where(self._has_range(), upper, np.inf)

    def _has_range(self) -> np.ndarray:
        lower = self._per_velocity(self.model.lowerPositionLimit, -np.inf)
        upper = self._per_velocity(self.model.upperPositionLimit, np.inf)
        return self.bounded & np.isfinite(lower) & np.isfinite(upper) & (upper > lower)

    @property
    def velocity_limit(self) -> np.ndarray:
        """Velocity limit per joint [rad/s]; +inf where the model gives none (0 in URDF)."""
        limit = np.array(self.model.velocityLimit, dtype=float)
        return np.where(limit > 0.0, limit, np.inf)

    @property
    def effort_limit(self) -> np.ndarray:
        """Effort limit per joint [N·m]; +inf where the model gives none (0 in URDF)."""
        limit = np.array(self.model.effortLimit, dtype=float)
        return np.where(limit > 0.0, limit, np.inf)

    def difference(self, q: np.ndarray, q_target: np.ndarray) -> np.ndarray:
        """Tangent vector from ``q`` to ``q_target`` (``q_target ⊖ q``), shape ``(nv,)``."""
        if self.euclidean:
            return q_target - q
        return pin.difference(self.model, q, q_target)

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Configuration reached from ``q`` by the tangent step ``dq`` (``q ⊕ dq``)."""
        if self.euclidean:
            return q + dq
        return pin.integrate(self.model, q, dq)

    def configurations(self, offsets: np.ndarray) -> np.ndarray:
        """Configurations ``q_home ⊕ δ`` for offsets of shape ``(N, nv)``, shape ``(N, nq)``."""
        if self.euclidean:
            return self.q_home + offsets
        return np.array([pin.integrate(self.model, self.q_home, d) for d in offsets])

    def check_configuration(self, q, name: str = "q") -> np.ndarray:
        """Return ``q`` as an array after checking its shape ``(nq,)`` and finiteness."""
        return check_state(q, self.nq, name)


def load_robot(
    source: str | Path,
    *,
    package_dirs: list[str] | None = None,
    lock: list[str] | None = None,
    name: str | None = None,
    armature="auto",
    home=None,
    balance_inertia: bool = False,
) -> Robot:
    """Load an arm by name (shipped or example-robot-data) or from a URDF file.

    Args:
        source: A name from :func:`known_robots`, or a path to a ``.urdf`` file.
        package_dirs: Folders searched for ``package://`` meshes of a URDF file.
        lock: Joints to fix at their home value. None locks the tool joints
            (names containing one of :data:`DEFAULT_LOCK_PATTERNS`); ``[]`` locks none.
        name: Name to give the robot; defaults to the source's stem.
        armature: Rotor inertia of the joints [kg·m²]: ``"auto"`` keeps the model's and gives
            geared joints that declare none a default (see :func:`default_armature`);
            ``"model"`` keeps the model's as they are; a number or per-joint list sets them.
        home: Home configuration of the prepared robot, shape ``(nq,)``; the model's
            reference posture (or neutral) by default. Kept inside the limits by a margin.
        balance_inertia: For a URDF file, balance each inertia that breaks the triangle
            inequality as MuJoCo's ``balanceinertia`` does (its principal moments set to their
            mean), with a notice, instead of refusing the file. This changes the model.

    Each of the returned robot's ``notices`` is also issued as a :class:`~rise_arm.errors.RiseArmNotice`
    warning. A URDF file is checked before it is read (:func:`rise_arm.model.urdf_checks.check_urdf`);
    an example-robot-data model whose file gives an impossible inertia is kept, with a notice.

    Raises:
        RobotError: Unknown name, missing, malformed or physically impossible URDF (urdfdom's
            errors included), unknown joint to lock, mimic joints, or no movable joint left.
    """
    notices = []
    read = read_source(source, package_dirs, notices, balance_inertia=balance_inertia)
    robot = prepare_robot(
        read.model,
        None,
        None,
        read.q0,
        lock=lock,
        name=name or read.label,
        source=read.text,
        notices=notices,
        armature=armature,
        home=home,
        mimics=read.mimics,
    )
    robot.urdf, robot.package_dirs = read.urdf, read.package_dirs
    # The meshes are read when something first draws the robot.
    robot.defer_geometry(replace(read.geometry, locked=robot.locked_joints))
    for notice in robot.notices:
        notify(f"{robot.name}: {notice}")
    return robot


def prepare_robot(
    model,
    visual,
    collision,
    q0,
    *,
    lock=None,
    name="robot",
    source="",
    notices=(),
    armature="auto",
    home=None,
    mimics=None,
):
    """Fix a floating root, lock joints, set rotor inertias and choose a home posture.

    Args:
        model: The Pinocchio model as loaded.
        visual: Visual geometry model, or None.
        collision: Collision geometry model, or None.
        q0: Reference configuration of ``model`` (locked joints keep their value in it).
        lock: Joint names to lock; None locks the tool joints.
        name: Robot name.
        source: Where the model came from.
        notices: Notices gathered so far.
        armature: ``"auto"``, ``"model"``, or rotor inertias [kg·m²]; see :func:`load_robot`.
        home: Home configuration of the prepared model, or None for ``q0``'s.
        mimics: Mimic joints of the URDF, name → master; locked with their master.

    Raises:
        RobotError: Unknown joint names, a mimic joint whose master is free, no movable
            joint left, a singular mass matrix, no posture that can be held, or bad armature values.
    """
    notices = list(notices)
    source_model, source_visual, source_collision, source_q0 = model, visual, collision, q0
    names = list(model.names)[1:]
    changed = reconcile_limits(model)
    if changed:
        notices.append(f"lower {', '.join(changed)} limits above the upper ones set to minus the upper ones")
    unique_frame_names(model)
    to_lock = []
    if model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer":
        to_lock.append(names[0])
        notices.append(f"floating root joint {names[0]!r} fixed at its reference placement")
    if lock is None:
        tools = tool_joints(model)
        if tools:
            notices.append(f"tool joints locked: {', '.join(tools)} (--lock '' keeps them)")
        to_lock += tools
        massless = [n for n in massless_joints(model, np.asarray(q0, dtype=float)) if n not in to_lock]
        if massless:
            notices.append(f"joints that move no inertia locked: {', '.join(massless)}")
        to_lock += massless
    else:
        unknown = [n for n in lock if n not in names]
        if unknown:
            hint = known_hint(unknown[0], names, label="joints")
            raise RobotError(f"cannot lock {', '.join(unknown)}: not joints of {name}; {hint}")
        to_lock += [n for n in lock if n not in to_lock]
    followers = locked_mimics(mimics or {}, to_lock, name)
    if followers:
        notices.append(f"mimic joints locked with their master: {', '.join(followers)}")
    to_lock += followers
    locking_notices = list(notices)
    q0 = np.asarray(q0, dtype=float)
    locked_q = {n: q0[model.idx_qs[model.getJointId(n)] :][: model.nqs[model.getJointId(n)]].copy() for n in to_lock}
    if to_lock:
        full = model
        ids = [full.getJointId(n) for n in to_lock]
        model, visual, collision = reduce_model(full, visual, collision, ids, q0, notices)
        q0 = restrict_configuration(full, model, q0)
    if model.nv == 0:
        if to_lock == names[:1] and names and notices and "floating root" in notices[-1]:
            raise RobotError(f"{name} has no joints besides its floating base (a drone?): nothing to track")
        raise RobotError(f"{name} has no movable joints left (locked: {', '.join(to_lock) or 'none'})")
    set_armature(model, armature, notices)
    check_mass_matrix(model, q0, name)
    if home is not None:
        q0 = np.array(home, dtype=float)
        if q0.shape != (model.nq,) or not np.all(np.isfinite(q0)):
            raise RobotError(f"home has shape {q0.shape}; expected {model.nq} finite values (nq of {name})")
    q_home = home_posture(model, q0)
    given = default_limits(model, q_home)
    for kind, joints in given.items():
        if joints:
            notices.append(f"no {kind} limit in the model for {', '.join(joints)}: default used (see inspect)")
    if home is None:
        q_home, overloaded = holdable_home(model, q_home, name, notices, may_lock=lock is None)
        if overloaded:
            locking_notices.append(
                f"joints that no posture within their limits relieves to under {TORQUE_SHARE:.0%} of their "
                f"effort limit against gravity locked: {', '.join(overloaded)}"
            )
            original = (source_model, source_visual, source_collision, source_q0)
            return prepare_robot(
                *original,
                lock=to_lock + overloaded,
                name=name,
                source=source,
                notices=locking_notices,
                armature=armature,
                mimics=mimics,
            )
    notices = tuple(dict.fromkeys(notices))
    return Robot(
        name, model, visual, collision, q_home, tuple(to_lock), notices, source, locked_q=locked_q, defaulted=given
    )
