"""The seed's planar biped as MJCF, and its MJX model with the indices we use.

Bodies: torso (root: slide x, slide z, hinge pitch), thigh_l/r (hip hinges), calf_l/r
(knee hinges); a sphere foot at each ankle is the only geometry that touches the floor.
Ankle torques are not actuators: they act between calf and ground (see `coords.py`).
Hip and knee motors are limited to +-motor_limit N m through their ctrlrange.
"""

from __future__ import annotations

import dataclasses
import weakref

import mujoco
from mujoco import mjx

from mjx_biped.errors import ConfigError
from mjx_biped.sim.settle import settled_qpos
from mjx_biped.struct import pytree, static_field

# Table 1 of the seed and the course's geometry (docs/model.md).
TORSO_MASS, TORSO_I, TORSO_COM, TORSO_LEN = 50.0, 1.5, 0.2868, 0.8
THIGH_MASS, THIGH_I, THIGH_COM, THIGH_LEN = 5.676, 0.09592, 0.1898, 0.3918
CALF_MASS, CALF_I, CALF_COM, CALF_LEN = 6.8952, 0.1535, 0.2384, 0.3810
TOTAL_MASS = TORSO_MASS + 2 * THIGH_MASS + 2 * CALF_MASS
HIP_HEIGHT = THIGH_LEN + CALF_LEN  # above the ankle, standing straight
GRAVITY = 9.81  # m/s^2, MuJoCo's default
CONDIM = 3  # foot-floor contacts: normal and two tangential directions
THIGH_RADIUS, CALF_RADIUS = 0.045, 0.04  # m: the drawn capsules (a knee this low has its thigh on the floor)
# rad, a human range (joint_ranges): the hip from 115 deg flexed (thigh forward: negative) to 35 deg
# extended, the knee from straight (with 6 deg of give) to 150 deg bent (calf back: positive)
HIP_RANGE, KNEE_RANGE = (-2.0, 0.6), (-0.1, 2.6)
LIMIT_TIMECONST = 0.005  # s: the limits' stiffness (MuJoCo's default 0.02 lets a 300 N m motor push 0.5 rad past)
ANKLE_MODES = ("fixed", "load", "off")
CONTACT_MODES = ("force", "height")

# qpos layout (qvel has the same layout: all joints are 1-dof).
QPOS_NAMES = ("root_x", "root_z", "root_pitch", "hip_l", "knee_l", "hip_r", "knee_r")
ACTUATORS = ("hip_l", "knee_l", "hip_r", "knee_r")


@dataclasses.dataclass(frozen=True)
class BipedConfig:
    """Physical and solver options of the model; all static for a given experiment."""

    timestep: float = 0.001
    friction: float = 2.0  # foot-floor Coulomb coefficient (the seed: infinite)
    foot_radius: float = 0.01
    ankle_limit: float = 74.0  # N m, the foot's support polygon: the most a foot carrying the whole weight takes
    # ankle torque limit: "fixed" +-ankle_limit while that foot is on the ground (the seed);
    # "load" +-F_n * ankle_limit / (M g), F_n that foot's contact normal force; "off" unlimited ("flipper")
    ankle: str = "fixed"
    ankle_limited: bool = True  # old name, always == (ankle != "off"); False sets ankle = "off"
    stance_only_ankle: bool = True  # ankle torque only while that foot is on the ground
    # a foot is "on the ground" when its contact normal force (the latest constraint solution)
    # exceeds contact_force; "height" is the old test: its sphere within contact_height of the floor
    contact: str = "force"
    contact_force: float = 1.0  # N (the body weighs 737 N): far above solver noise, far below a loaded foot
    contact_height: float = 0.002  # m, only for contact = "height"
    motor_limit: float = 300.0  # N m, peak |torque| of each hip and knee motor; inf: the seed's unlimited motors
    solver: str = "newton"  # newton | cg
    iterations: int = 4
    ls_iterations: int = 8
    solref_timeconst: float = 0.02
    cone: str = "pyramidal"
    # hips and knees within HIP_RANGE and KNEE_RANGE (MuJoCo joint limits: a knee that bends one
    # way, no leg that spins); off: the seed's free joints
    joint_ranges: bool = False

    def __post_init__(self) -> None:
        checks = {
            "timestep": 0 < self.timestep <= 0.01,
            "friction": self.friction > 0,
            "foot_radius": 0 < self.foot_radius <= 0.1,
            "ankle_limit": self.ankle_limit >= 0,
            "ankle": self.ankle in ANKLE_MODES,
            "contact": self.contact in CONTACT_MODES,
            "contact_force": 0 <= self.contact_force < float("inf"),
            "contact_height": self.contact_height >= 0,
            "motor_limit": self.motor_limit > 0,
            "solver": self.solver in ("newton", "cg"),
            "iterations": self.iterations >= 1,
            "ls_iterations": self.ls_iterations >= 1,
            "solref_timeconst": self.solref_timeconst >= 2 * self.timestep,
            "cone": self.cone in ("pyramidal", "elliptic"),
        }
        for key, ok in checks.items():
            if not ok:
                raise ConfigError(f"model.{key}: invalid value {getattr(self, key)!r}")
        # the old bool is an alias: ankle_limited = false means ankle = "off"
        if not self.ankle_limited and self.ankle == "load":
            raise ConfigError('model.ankle_limited: false (the old "off") contradicts ankle = "load"; leave it out')
        if not self.ankle_limited:
            object.__setattr__(self, "ankle", "off")
        object.__setattr__(self, "ankle_limited", self.ankle != "off")

    @property
    def ankle_lever(self) -> float:
        """m: "load" mode's |tau| <= F_n * ankle_lever, so the whole weight on one foot gives ankle_limit."""
        return self.ankle_limit / (TOTAL_MASS * GRAVITY)


def mjcf(cfg: BipedConfig = BipedConfig()) -> str:
    """The MJCF text of the biped for `cfg` (what logs attach and replay loads)."""
    r = cfg.foot_radius
    mu = cfg.friction
    lim = cfg.motor_limit
    limits = f' ctrllimited="true" ctrlrange="{-lim} {lim}"' if lim < float("inf") else ""

    stiff = f' solreflimit="{LIMIT_TIMECONST} 1"'
    hip_range = f' range="{HIP_RANGE[0]} {HIP_RANGE[1]}"{stiff}' if cfg.joint_ranges else ""
    knee_range = f' range="{KNEE_RANGE[0]} {KNEE_RANGE[1]}"{stiff}' if cfg.joint_ranges else ""

    def leg(side: str, y: float, rgba: str) -> str:
        return f"""
      <body name="thigh_{side}" pos="0 {y} 0">
        <joint name="hip_{side}" type="hinge" axis="0 1 0"{hip_range}/>
        <inertial pos="0 0 {-THIGH_COM}" mass="{THIGH_MASS}" diaginertia="{THIGH_I} {THIGH_I} {THIGH_I}"/>
        <geom type="capsule" fromto="0 0 0 0 0 {-THIGH_LEN}" size="{THIGH_RADIUS}" rgba="{rgba}"/>
        <site name="knee_{side}" pos="0 0 {-THIGH_LEN}"/>
        <body name="calf_{side}" pos="0 0 {-THIGH_LEN}">
          <joint name="knee_{side}" type="hinge" axis="0 1 0"{knee_range}/>
          <inertial pos="0 0 {-CALF_COM}" mass="{CALF_MASS}" diaginertia="{CALF_I} {CALF_I} {CALF_I}"/>
          <geom type="capsule" fromto="0 0 0 0 0 {-CALF_LEN}" size="{CALF_RADIUS}" rgba="{rgba}"/>
          <geom name="foot_{side}" type="sphere" pos="0 0 {-CALF_LEN}" size="{r}" rgba="0.1 0.1 0.1 1"/>
          <site name="ankle_{side}" pos="0 0 {-CALF_LEN}"/>
        </body>
      </body>"""

    return f"""<mujoco model="seed_biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{cfg.timestep}" iterations="{cfg.iterations}"
          ls_iterations="{cfg.ls_iterations}" solver="{cfg.solver.upper() if cfg.solver == "cg" else "Newton"}"
          cone="{cfg.cone}"/>
  <default>
    <geom contype="0" conaffinity="0" mass="0"/>
  </default>
  <visual><global offwidth="640" offheight="480"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".3 .35 .4" rgb2=".2 .25 .3" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="0 -3 4" dir="0 1 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid"/>
    <body name="torso" pos="0 0 {HIP_HEIGHT + r}">
      <camera name="side" pos="0 -3.5 0.1" xyaxes="1 0 0 0 0 1" mode="trackcom"/>
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 {TORSO_COM}" mass="{TORSO_MASS}" diaginertia="{TORSO_I} {TORSO_I} {TORSO_I}"/>
      <geom type="capsule" fromto="0 0 0.05 0 0 {TORSO_LEN - 0.1}" size="0.1" rgba="0.8 0.6 0.3 1"/>
      <geom type="sphere" pos="0 0 {TORSO_LEN - 0.05}" size="0.05" rgba="0.8 0.6 0.3 1"/>
      <site name="hip" pos="0 0 0"/>
      <site name="head" pos="0 0 {TORSO_LEN}"/>{leg("l", 0.1, "0.3 0.5 0.8 1")}{leg("r", -0.1, "0.8 0.3 0.3 1")}
    </body>
  </worldbody>
  <contact>
    <pair geom1="foot_l" geom2="floor" condim="{CONDIM}" friction="{mu} {mu} 0.005 0.0001 0.0001"
          solref="{cfg.solref_timeconst} 1"/>
    <pair geom1="foot_r" geom2="floor" condim="{CONDIM}" friction="{mu} {mu} 0.005 0.0001 0.0001"
          solref="{cfg.solref_timeconst} 1"/>
  </contact>
  <actuator>
    {"".join(f'<motor name="{a}" joint="{a}"{limits}/>' for a in ACTUATORS)}
  </actuator>
</mujoco>
"""


@pytree
class Biped:
    """The MJX model plus the static indices that episodes and controllers use."""

    mx: mjx.Model
    config: BipedConfig = static_field()
    torso: int = static_field(default=1)
    calves: tuple[int, int] = static_field(default=(3, 5))
    ankle_sites: tuple[int, int] = static_field(default=(0, 0))
    knee_sites: tuple[int, int] = static_field(default=(0, 0))
    hip_site: int = static_field(default=0)
    head_site: int = static_field(default=0)
    foot_geoms: tuple[int, int] = static_field(default=(0, 0))
    settled_qpos: tuple[float, ...] = static_field(default=())  # `settle.settled_qpos` of this model (float64)


# the MJCF text each `native_model` was compiled from, for `source_mjcf`
_SOURCES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def native_model(cfg: BipedConfig = BipedConfig(), xml: str | None = None) -> mujoco.MjModel:
    """The native MuJoCo model, built from `xml` (e.g. a logged MJCF) or from `cfg`."""
    text = xml if xml is not None else mjcf(cfg)
    m = mujoco.MjModel.from_xml_string(text)
    _SOURCES[m] = text
    return m


def source_mjcf(m: mujoco.MjModel) -> str | None:
    """The MJCF text `native_model` compiled `m` from; None for a model built otherwise."""
    return _SOURCES.get(m)


def site_ids(m: mujoco.MjModel) -> dict[str, int]:
    return {
        name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
        for name in ("ankle_l", "ankle_r", "knee_l", "knee_r", "hip", "head")
    }


def foot_geom_ids(m: mujoco.MjModel) -> tuple[int, int]:
    return tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{s}") for s in "lr")


def load(cfg: BipedConfig = BipedConfig(), xml: str | None = None) -> Biped:
    """Build the MJX biped for `cfg` (or from a logged MJCF text, without touching disk)."""
    m = native_model(cfg, xml)
    body = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
    s = site_ids(m)
    return Biped(
        mx=mjx.put_model(m),
        config=cfg,
        torso=body("torso"),
        calves=(body("calf_l"), body("calf_r")),
        ankle_sites=(s["ankle_l"], s["ankle_r"]),
        knee_sites=(s["knee_l"], s["knee_r"]),
        hip_site=s["hip"],
        head_site=s["head"],
        foot_geoms=foot_geom_ids(m),
        settled_qpos=tuple(float(v) for v in settled_qpos(m)),
    )
