"""MJCF models of the KUKA LBR iiwa arms, the hand and the wiping tool, generated from facts.

The kinematic facts come from SPEC.md ("The robots"): seven revolute joints with axes
z, y, z, -y, z, y, z from the base; base->shoulder, shoulder->elbow, elbow->wrist and
wrist->flange distances; joint position and speed limits. All link frames are aligned
with the base frame in the zero configuration, so the flange of the zero configuration
sits straight above the base at the sum of the four distances.

No robot meshes are downloaded: links are rounded primitives (capsules, cylinders,
spheres) in light grey with orange joint rings. The same capsules are the collision
geometry, so arm-to-arm distances are exact and cheap (``mj_geomDistance`` on capsules).

`compliant-ds build-assets` writes the generated files into ``assets/``; the scene
builder loads them from there, and a test checks that they are up to date.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

ASSETS_DIR = Path(__file__).resolve().parent.parent / "assets"

JOINT_AXES: tuple[tuple[int, int, int], ...] = (
    (0, 0, 1),
    (0, 1, 0),
    (0, 0, 1),
    (0, -1, 0),
    (0, 0, 1),
    (0, 1, 0),
    (0, 0, 1),
)
"""Joint axes from the base, in the base frame of the zero configuration."""

# Height of joint 1 above the mounting plate and of joint 7 above joint 6 (iiwa data sheet);
# the facts fix only their sums with the other link pieces.
_J1_HEIGHT = 0.1575
_J6_TO_J7 = 0.081


@dataclasses.dataclass(frozen=True)
class ArmVariant:
    """Facts that distinguish one iiwa arm from another."""

    name: str
    base_to_shoulder: float
    shoulder_to_elbow: float
    elbow_to_wrist: float
    wrist_to_flange: float
    joint_limits_deg: tuple[float, ...]
    joint_speed_limits_deg_s: tuple[float, ...]
    link_masses_kg: tuple[float, ...]
    joint_torque_limits_nm: tuple[float, ...]

    @property
    def joint_limits(self) -> np.ndarray:
        """Joint position limits (rad), shape (7,)."""
        return np.deg2rad(np.asarray(self.joint_limits_deg))

    @property
    def joint_speed_limits(self) -> np.ndarray:
        """Joint speed limits (rad/s), shape (7,)."""
        return np.deg2rad(np.asarray(self.joint_speed_limits_deg_s))

    @property
    def flange_height(self) -> float:
        """Height of the flange above the base in the zero configuration (m)."""
        return (
            self.base_to_shoulder
            + self.shoulder_to_elbow
            + self.elbow_to_wrist
            + self.wrist_to_flange
        )

    def joint_positions_zero(self) -> np.ndarray:
        """Heights of joints 1..7 above the base in the zero configuration, shape (7,)."""
        j2 = self.base_to_shoulder
        j4 = j2 + self.shoulder_to_elbow
        j6 = j4 + self.elbow_to_wrist
        return np.array(
            [
                _J1_HEIGHT,
                j2,
                j2 + self.shoulder_to_elbow / 2,
                j4,
                j4 + self.elbow_to_wrist / 2,
                j6,
                j6 + _J6_TO_J7,
            ]
        )


_LIMITS_DEG = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0)

IIWA7 = ArmVariant(
    name="iiwa7",
    base_to_shoulder=0.340,
    shoulder_to_elbow=0.400,
    elbow_to_wrist=0.400,
    wrist_to_flange=0.126,
    joint_limits_deg=_LIMITS_DEG,
    joint_speed_limits_deg_s=(98.0, 98.0, 100.0, 130.0, 140.0, 180.0, 180.0),
    link_masses_kg=(3.4, 3.4, 3.0, 2.7, 1.7, 1.8, 0.3),
    joint_torque_limits_nm=(176.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0),
)

IIWA14 = ArmVariant(
    name="iiwa14",
    base_to_shoulder=0.360,
    shoulder_to_elbow=0.420,
    elbow_to_wrist=0.400,
    wrist_to_flange=0.126,
    joint_limits_deg=_LIMITS_DEG,
    joint_speed_limits_deg_s=(85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0),
    link_masses_kg=(4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3),
    joint_torque_limits_nm=(320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0),
)

ARM_VARIANTS: dict[str, ArmVariant] = {v.name: v for v in (IIWA7, IIWA14)}

# Joint servo gains (N m/rad and N m s/rad). The servo is a PD law on a commanded joint
# position and velocity; damping dominates so the arm behaves as a velocity-controlled,
# compliant robot that a mouse spring can push visibly.
SERVO_KP = (800.0, 800.0, 500.0, 500.0, 200.0, 100.0, 50.0)
SERVO_KV = (120.0, 120.0, 60.0, 60.0, 25.0, 12.0, 6.0)
ARMATURE = (0.4, 0.4, 0.2, 0.2, 0.1, 0.05, 0.05)

_LINK_RADII = (0.075, 0.07, 0.068, 0.064, 0.06, 0.055, 0.042)


def _fmt(values: np.ndarray | tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


def _link_body(index: int, variant: ArmVariant, child: str) -> str:
    """One moving link: joint, capsule from this joint to the next, orange joint ring."""
    heights = np.append(variant.joint_positions_zero(), variant.flange_height)
    z0 = heights[index]
    length = heights[index + 1] - z0
    radius = _LINK_RADII[index]
    axis = JOINT_AXES[index]
    limit = variant.joint_limits[index]
    mass = variant.link_masses_kg[index]
    # Inertia of a solid cylinder of the link's size about its centre.
    ixx = mass * (3 * radius**2 + length**2) / 12
    izz = mass * radius**2 / 2
    ring_euler = "0 0 0" if axis[2] else "90 0 0"
    # Capsules from joint to joint: their round caps give the links their rounded look.
    capsule = (
        f'<geom name="link{index + 1}" class="iiwa_link" type="capsule" size="{radius:.4g}" '
        f'fromto="0 0 0 0 0 {length:.6g}"/>'
        if index < 6
        else f'<geom name="link{index + 1}" class="iiwa_link" type="cylinder" '
        f'size="{radius:.4g} {length / 2:.4g}" pos="0 0 {length / 2:.4g}"/>'
    )
    return f"""
<body name="link{index + 1}" pos="0 0 {z0 - (heights[index - 1] if index else 0.0):.6g}"
      gravcomp="1">
  <inertial pos="0 0 {length / 2:.6g}" mass="{mass:.4g}"
            diaginertia="{ixx:.5g} {ixx:.5g} {izz:.5g}"/>
  <joint name="joint{index + 1}" axis="{_fmt(axis)}" range="{-limit:.12g} {limit:.12g}"
         armature="{ARMATURE[index]:.4g}" damping="0.5"/>
  {capsule}
  <geom class="iiwa_ring" type="cylinder" size="{radius * 1.04:.4g} {radius * 0.28:.4g}"
        euler="{ring_euler}"/>
  {child}
</body>"""


def arm_mjcf(variant: ArmVariant) -> str:
    """The MJCF text of one arm with a ``flange`` site (z axis = tool axis)."""
    heights = np.append(variant.joint_positions_zero(), variant.flange_height)
    flange_offset = variant.flange_height - heights[6]
    inner = (
        f'<site name="flange" pos="0 0 {flange_offset:.6g}" size="0.01" rgba="1 0.5 0 0"/>'
        f'\n<geom class="iiwa_ring" type="cylinder" size="0.032 0.006" '
        f'pos="0 0 {flange_offset - 0.006:.6g}"/>'
    )
    for index in reversed(range(7)):
        inner = _link_body(index, variant, inner)
    limits = variant.joint_limits
    actuators = "\n".join(
        f'  <general name="servo{i + 1}" joint="joint{i + 1}" gainprm="1" biastype="affine" '
        f'biasprm="0 {-SERVO_KP[i]:.6g} {-SERVO_KV[i]:.6g}" '
        f'forcerange="{-variant.joint_torque_limits_nm[i]:.6g} '
        f'{variant.joint_torque_limits_nm[i]:.6g}"/>'
        for i in range(7)
    )
    return f"""<!-- Generated by `compliant-ds build-assets` from app/robot_models.py: do not edit. -->
<mujoco model="{variant.name}">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="iiwa_link">
      <geom material="iiwa_grey" contype="2" conaffinity="1" group="1" density="0"/>
    </default>
    <default class="iiwa_ring">
      <geom material="iiwa_orange" contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>
  <asset>
    <material name="iiwa_grey" rgba="0.86 0.87 0.89 1" specular="0.4" shininess="0.6"/>
    <material name="iiwa_orange" rgba="1.0 0.47 0.07 1" specular="0.3" shininess="0.4"/>
    <material name="iiwa_dark" rgba="0.25 0.26 0.28 1" specular="0.2"/>
  </asset>
  <custom>
    <numeric name="joint_speed_limits" data="{_fmt(variant.joint_speed_limits)}"/>
    <numeric name="joint_position_limits" data="{_fmt(limits)}"/>
  </custom>
  <worldbody>
    <body name="base">
      <geom name="base_plate" type="cylinder" size="0.11 0.01" pos="0 0 0.01"
            material="iiwa_dark" contype="2" conaffinity="1" group="1"/>
      <geom name="base_link" class="iiwa_link" type="cylinder" size="0.085 {_J1_HEIGHT / 2:.4g}"
            pos="0 0 {_J1_HEIGHT / 2:.4g}"/>
      {inner}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


def _finger(index: int, n_fingers: int) -> str:
    """A two-phalanx finger on the palm rim that curls towards the palm axis."""
    angle = 2 * np.pi * index / n_fingers
    c, s = np.cos(angle), np.sin(angle)
    # Hinge axis tangent to the rim, so positive rotation curls the finger inwards.
    axis = (-s, c, 0.0)
    return f"""
    <body name="finger{index}_proximal" pos="{0.046 * c:.5g} {0.046 * s:.5g} 0.018">
      <joint name="finger{index}_proximal" axis="{_fmt(axis)}" range="-0.35 1.6"
             armature="0.0005" damping="0.01"/>
      <geom class="hand_finger" type="capsule" size="0.012" fromto="0 0 0 0 0 0.05"/>
      <body name="finger{index}_distal" pos="0 0 0.05">
        <joint name="finger{index}_distal" axis="{_fmt(axis)}" range="0 1.3"
               armature="0.0003" damping="0.005"/>
        <geom class="hand_finger" type="capsule" size="0.011" fromto="0 0 0 0 0 0.042"/>
        <geom class="hand_tip" type="sphere" size="0.0125" pos="0 0 0.042"/>
      </body>
    </body>"""


HAND_FINGERS = 3
FINGER_KP = 2.0
FINGER_KV = 0.04


def hand_mjcf(n_fingers: int = HAND_FINGERS) -> str:
    """A simplified three-finger hand with a cupped palm and a ``palm`` site.

    The palm site's z axis is the palm normal (pointing out of the palm, along the
    flange axis). Each finger joint has a position servo; the hand closure c in [0, 1]
    maps to joint targets (see `app.robot.hand_joint_targets`).
    """
    fingers = "".join(_finger(i, n_fingers) for i in range(n_fingers))
    actuators = "\n".join(
        f'  <position name="finger{i}_{part}" joint="finger{i}_{part}" kp="{FINGER_KP}" '
        f'kv="{FINGER_KV}" ctrlrange="-0.35 1.6"/>'
        for i in range(n_fingers)
        for part in ("proximal", "distal")
    )
    rim = "".join(
        f'\n    <geom class="hand_palm" type="capsule" size="0.009" '
        f'fromto="{0.05 * np.cos(a):.5g} {0.05 * np.sin(a):.5g} 0.012 '
        f'{0.05 * np.cos(a + np.pi / 3):.5g} {0.05 * np.sin(a + np.pi / 3):.5g} 0.012"/>'
        for a in np.linspace(0, 2 * np.pi, 6, endpoint=False)
    )
    return f"""<!-- Generated by `compliant-ds build-assets` from app/robot_models.py: do not edit. -->
<mujoco model="hand">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="hand_palm">
      <geom material="hand_dark" contype="2" conaffinity="1" group="1" friction="1.2 0.02 0.001"
            density="1200"/>
    </default>
    <default class="hand_finger">
      <geom material="hand_grey" contype="2" conaffinity="1" group="1" friction="1.5 0.02 0.001"
            density="900"/>
    </default>
    <default class="hand_tip">
      <geom material="iiwa_orange_hand" contype="2" conaffinity="1" group="1"
            friction="1.5 0.02 0.001" density="900"/>
    </default>
  </default>
  <asset>
    <material name="hand_dark" rgba="0.22 0.23 0.25 1" specular="0.2"/>
    <material name="hand_grey" rgba="0.8 0.81 0.83 1" specular="0.4"/>
    <material name="iiwa_orange_hand" rgba="1.0 0.47 0.07 1"/>
  </asset>
  <worldbody>
    <body name="palm" gravcomp="1">
      <geom class="hand_palm" type="cylinder" size="0.055 0.008" pos="0 0 0.008"/>{rim}
      <site name="palm" pos="0 0 0.04" size="0.008" rgba="0.1 0.6 1 0.0"/>{fingers}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


def wiping_tool_mjcf() -> str:
    """A flange-mounted wiping tool: a shaft with a rubber ball tip and a ``tool_tip`` site."""
    return """<!-- Generated by `compliant-ds build-assets` from app/robot_models.py: do not edit. -->
<mujoco model="wiping_tool">
  <compiler angle="radian" autolimits="true"/>
  <asset>
    <material name="tool_dark" rgba="0.22 0.23 0.25 1"/>
    <material name="tool_tip" rgba="1.0 0.47 0.07 1"/>
  </asset>
  <worldbody>
    <body name="tool" gravcomp="1">
      <geom type="cylinder" size="0.035 0.01" pos="0 0 0.01" material="tool_dark"
            contype="2" conaffinity="1" group="1" mass="0.2"/>
      <geom type="capsule" size="0.015" fromto="0 0 0.02 0 0 0.11" material="tool_dark"
            contype="2" conaffinity="1" group="1" mass="0.2"/>
      <geom name="tool_tip" type="sphere" size="0.025" pos="0 0 0.13" material="tool_tip"
            contype="2" conaffinity="1" group="1" mass="0.05" friction="0.3 0.01 0.001"/>
      <site name="tool_tip" pos="0 0 0.155" size="0.006" rgba="0 0 0 0"/>
    </body>
  </worldbody>
</mujoco>
"""


def generated_assets() -> dict[str, str]:
    """File name -> MJCF text of every generated asset."""
    files = {f"{v.name}.xml": arm_mjcf(v) for v in ARM_VARIANTS.values()}
    files["hand.xml"] = hand_mjcf()
    files["wiping_tool.xml"] = wiping_tool_mjcf()
    return files


def write_assets(directory: Path = ASSETS_DIR) -> list[Path]:
    """Write every generated asset into ``directory``; returns the paths written."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in generated_assets().items():
        path = directory / name
        path.write_text(text)
        paths.append(path)
    return paths
