"""Read COMAN's URDF and SRDF into one immutable description (no ROS, no simulator)."""
from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PACKAGE = "coman_description"

# The limbs, in the order of the SRDF groups; each is one impedance process.
LIMBS = ("waist", "right_leg", "left_leg", "right_arm", "left_arm")

# Sensors of the real robot. F/T: topic suffix (/ft/<name>) -> frame of the URDF where the sensor sits.
IMU_FRAME = "imu_link"
FT_SENSORS = {"l_ankle": "l_leg_ft", "r_ankle": "r_leg_ft", "l_arm": "l_arm_ft", "r_arm": "r_arm_ft"}


def _share_file(*parts: str) -> Path:
    """A file of this package: the source tree when installed in development mode, else the ament share dir."""
    source = Path(__file__).resolve().parents[1].joinpath(*parts)
    if source.is_file():
        return source
    from ament_index_python.packages import get_package_share_directory  # only for installed (colcon/pip) layouts

    return Path(get_package_share_directory(PACKAGE)).joinpath(*parts)


def urdf_path() -> Path:
    return _share_file("urdf", "coman.urdf")


def srdf_path() -> Path:
    return _share_file("srdf", "coman.srdf")


@dataclass(frozen=True)
class RobotDescription:
    """Joint-space facts in the project's joint order (arrays are read-only)."""

    joint_names: tuple[str, ...]
    limbs: dict[str, tuple[str, ...]]
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray
    damping: np.ndarray
    armature: np.ndarray
    home: np.ndarray
    frames: tuple[str, ...]
    urdf: Path

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def index(self, names) -> np.ndarray:
        """Indices of `names` in the project's joint order (KeyError names the unknown joint)."""
        lookup = self._lookup
        try:
            return np.fromiter((lookup[n] for n in names), dtype=np.intp)
        except KeyError as err:
            raise KeyError(f"unknown joint {err.args[0]!r}") from None

    def limb_index(self, limb: str) -> np.ndarray:
        if limb not in self.limbs:
            raise KeyError(f"unknown limb {limb!r}; limbs are {', '.join(self.limbs)}")
        return self.index(self.limbs[limb])

    def limb_of(self, joint: str) -> str:
        for limb, joints in self.limbs.items():
            if joint in joints:
                return limb
        raise KeyError(f"unknown joint {joint!r}")

    @functools.cached_property
    def _lookup(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.joint_names)}


def _chain(parent_of: dict[str, tuple[str, str]], base: str, tip: str) -> list[str]:
    """Movable joints from base link to tip link, root to tip."""
    joints, link = [], tip
    while link != base:
        if link not in parent_of:
            raise ValueError(f"SRDF chain {base}->{tip}: {tip} does not descend from {base}")
        joint, link = parent_of[link]
        joints.append(joint)
    return joints[::-1]


@functools.lru_cache(maxsize=None)
def load_description() -> RobotDescription:
    urdf = ET.parse(urdf_path()).getroot()
    srdf = ET.parse(srdf_path()).getroot()
    movable = {}
    parent_of = {}
    for j in urdf.findall("joint"):
        name, jtype = j.get("name"), j.get("type")
        parent_of[j.find("child").get("link")] = (name, j.find("parent").get("link"))
        if jtype in ("revolute", "continuous", "prismatic"):
            movable[name] = j
    reflected = {}
    for t in urdf.findall("transmission"):
        joint = t.find("joint").get("name")
        act = t.find("actuator")
        ratio = float(act.findtext("mechanicalReduction", "1"))
        reflected[joint] = ratio**2 * float(act.findtext("rotorInertia", "0"))

    limbs = {}
    for g in srdf.iter("group"):
        chain = g.find("chain")
        limbs[g.get("name")] = tuple(
            n for n in _chain(parent_of, chain.get("base_link"), chain.get("tip_link")) if n in movable
        )
    if tuple(limbs) != LIMBS:
        raise ValueError(f"SRDF groups {tuple(limbs)} differ from the limbs {LIMBS}")
    names = tuple(n for limb in LIMBS for n in limbs[limb])
    if sorted(names) != sorted(movable):
        raise ValueError("the SRDF limbs do not cover the URDF's movable joints exactly once")

    def attr(tag, key):
        return np.array([float(movable[n].find(tag).get(key, 0.0)) for n in names])

    home_state = srdf.find("group_state[@name='home']")
    home_map = {j.get("name"): float(j.get("value")) for j in home_state.iter("joint")}
    arrays = dict(
        lower=attr("limit", "lower"),
        upper=attr("limit", "upper"),
        velocity_limit=attr("limit", "velocity"),
        effort_limit=attr("limit", "effort"),
        damping=attr("dynamics", "damping"),
        armature=np.array([reflected.get(n, 0.0) for n in names]),
        home=np.array([home_map[n] for n in names]),
    )
    for a in arrays.values():
        a.setflags(write=False)
    return RobotDescription(
        joint_names=names,
        limbs=limbs,
        frames=tuple(link.get("name") for link in urdf.findall("link")),
        urdf=urdf_path(),
        **arrays,
    )


def build_pinocchio_model():
    """Floating-base pinocchio model of the URDF, with each joint's armature (reflected rotor inertia) set.

    The free-flyer's configuration is [x y z qx qy qz qw] of the Waist in the world; `model_joint_index`
    maps the project's joint order into pinocchio's q (idx_q) and v (idx_v).
    """
    import pinocchio as pin

    desc = load_description()
    model = pin.buildModelFromUrdf(str(desc.urdf), pin.JointModelFreeFlyer())
    for name, armature in zip(desc.joint_names, desc.armature):
        jid = model.getJointId(name)
        model.armature[model.joints[jid].idx_v] = armature
    return model


def model_joint_index(model) -> tuple[np.ndarray, np.ndarray]:
    """(idx_q, idx_v) of the project's joints in a pinocchio model's q and v."""
    desc = load_description()
    jids = [model.getJointId(n) for n in desc.joint_names]
    return (
        np.array([model.joints[j].idx_q for j in jids], dtype=np.intp),
        np.array([model.joints[j].idx_v for j in jids], dtype=np.intp),
    )
