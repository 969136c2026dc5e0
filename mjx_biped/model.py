"""The seed's planar biped as MJCF, and its MJX model with the indices we use.

Bodies: torso (root: slide x, slide z, hinge pitch), thigh_l/r (hip hinges), calf_l/r
(knee hinges); a sphere foot at each ankle is the only geometry that touches the floor.
Ankle torques are not actuators: they act between calf and ground (see `coords.py`).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from mujoco import mjx

from mjx_biped.errors import ConfigError
from mjx_biped.struct import pytree, static_field

# Table 1 of the seed and the course's geometry (../shared/reference/biped-model.md).
TORSO_MASS, TORSO_I, TORSO_COM, TORSO_LEN = 50.0, 1.5, 0.2868, 0.8
THIGH_MASS, THIGH_I, THIGH_COM, THIGH_LEN = 5.676, 0.09592, 0.1898, 0.3918
CALF_MASS, CALF_I, CALF_COM, CALF_LEN = 6.8952, 0.1535, 0.2384, 0.3810
TOTAL_MASS = TORSO_MASS + 2 * THIGH_MASS + 2 * CALF_MASS
HIP_HEIGHT = THIGH_LEN + CALF_LEN  # above the ankle, standing straight

# qpos layout (qvel has the same layout: all joints are 1-dof).
QPOS_NAMES = ("root_x", "root_z", "root_pitch", "hip_l", "knee_l", "hip_r", "knee_r")
ACTUATORS = ("hip_l", "knee_l", "hip_r", "knee_r")


@dataclasses.dataclass(frozen=True)
class BipedConfig:
    """Physical and solver options of the model; all static for a given experiment."""

    timestep: float = 0.001
    friction: float = 2.0  # foot-floor Coulomb coefficient (the seed: infinite)
    foot_radius: float = 0.01
    ankle_limit: float = 74.0  # N m, the foot's support polygon
    ankle_limited: bool = True  # False: the seed's unlimited-ankle "flipper"
    stance_only_ankle: bool = True  # ankle torque only while that foot is on the ground
    contact_height: float = 0.002  # a foot whose sphere is this close to the floor is "on"
    solver: str = "newton"  # newton | cg
    iterations: int = 4
    ls_iterations: int = 8
    solref_timeconst: float = 0.02
    cone: str = "pyramidal"

    def __post_init__(self) -> None:
        checks = {
            "timestep": 0 < self.timestep <= 0.01,
            "friction": self.friction > 0,
            "foot_radius": 0 < self.foot_radius <= 0.1,
            "ankle_limit": self.ankle_limit >= 0,
            "contact_height": self.contact_height >= 0,
            "solver": self.solver in ("newton", "cg"),
            "iterations": self.iterations >= 1,
            "ls_iterations": self.ls_iterations >= 1,
            "solref_timeconst": self.solref_timeconst >= 2 * self.timestep,
            "cone": self.cone in ("pyramidal", "elliptic"),
        }
        for key, ok in checks.items():
            if not ok:
                raise ConfigError(f"model.{key}: invalid value {getattr(self, key)!r}")

    @property
    def ankle_max(self) -> float:
        return self.ankle_limit if self.ankle_limited else float("inf")


def mjcf(cfg: BipedConfig = BipedConfig()) -> str:
    """The MJCF text of the biped for `cfg` (what logs attach and replay loads)."""
    r = cfg.foot_radius
    mu = cfg.friction

    def leg(side: str, y: float, rgba: str) -> str:
        return f"""
      <body name="thigh_{side}" pos="0 {y} 0">
        <joint name="hip_{side}" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 {-THIGH_COM}" mass="{THIGH_MASS}" diaginertia="{THIGH_I} {THIGH_I} {THIGH_I}"/>
        <geom type="capsule" fromto="0 0 0 0 0 {-THIGH_LEN}" size="0.045" rgba="{rgba}"/>
        <site name="knee_{side}" pos="0 0 {-THIGH_LEN}"/>
        <body name="calf_{side}" pos="0 0 {-THIGH_LEN}">
          <joint name="knee_{side}" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 {-CALF_COM}" mass="{CALF_MASS}" diaginertia="{CALF_I} {CALF_I} {CALF_I}"/>
          <geom type="capsule" fromto="0 0 0 0 0 {-CALF_LEN}" size="0.04" rgba="{rgba}"/>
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
    <pair geom1="foot_l" geom2="floor" condim="3" friction="{mu} {mu} 0.005 0.0001 0.0001"
          solref="{cfg.solref_timeconst} 1"/>
    <pair geom1="foot_r" geom2="floor" condim="3" friction="{mu} {mu} 0.005 0.0001 0.0001"
          solref="{cfg.solref_timeconst} 1"/>
  </contact>
  <actuator>
    {"".join(f'<motor name="{a}" joint="{a}"/>' for a in ACTUATORS)}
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


def native_model(cfg: BipedConfig = BipedConfig(), xml: str | None = None) -> mujoco.MjModel:
    """The native MuJoCo model, built from `xml` (e.g. a logged MJCF) or from `cfg`."""
    return mujoco.MjModel.from_xml_string(xml if xml is not None else mjcf(cfg))


def site_ids(m: mujoco.MjModel) -> dict[str, int]:
    return {
        name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
        for name in ("ankle_l", "ankle_r", "knee_l", "knee_r", "hip", "head")
    }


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
    )


def standing_qpos() -> np.ndarray:
    """qpos of the straight-legged standing pose (all zeros by construction)."""
    return np.zeros(len(QPOS_NAMES))
