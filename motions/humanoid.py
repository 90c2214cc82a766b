"""The pointing-amp humanoid, written here with ``mujoco.MjSpec``.

Conventions (everything in the project follows them):

* z up, metres, radians inside the model (degrees only in the tables below);
* the character stands at the origin facing +x; its left is +y;
* every 3-DoF joint is three hinges about body-frame axes, composed as intrinsic rotations in the
  order listed (x: roll in the frontal plane, y: pitch in the sagittal plane, z: yaw/twist about the
  long axis); trunk, neck and hips use x-y-z, the shoulder y-x-z (see ``SHOULDER``).
  The elbow hinges about −y so that flexion is positive, the knee about +y (flexion positive too);
* q = 0 is a neutral upright stance with the arms hanging straight down, palms facing the thighs.

A ~1.70 m adult: segment lengths follow Winter's anthropometric fractions of the stature (shoulder
height 0.82 H, hip 0.53 H, knee 0.29 H, upper arm 0.18 H, forearm 0.15 H, hand 0.11 H) and segment
masses his mass fractions of a 65 kg body. PD gains, torque limits and armature are those of the
AMP humanoid of IsaacGymEnvs (``../shared/reference/amp_anchors.md`` §1.1); the wrist, which that model
lacks, gets gains scaled to the hand's inertia.

Two embodiments come from the one source :func:`build_spec`:

* ``full_body``: free root joint at the pelvis, legs, a floor, foot contacts;
* ``upper_body``: the pelvis welded to the world at standing height, legs dropped, no contacts at all
  (the CPU default for learning).

The left side is generated from the right side by reflection y → −y, so the model is exactly
left/right symmetric and :mod:`motions.mirror` can mirror any configuration by a sign rule.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

EMBODIMENTS = ("full_body", "upper_body")
TIMESTEP = 1.0 / 120.0
STATURE = 1.70
PELVIS_HEIGHT = 0.955
"""World height of the pelvis origin when standing with q = 0 (the feet touch the floor)."""


@dataclasses.dataclass(frozen=True)
class HingeSpec:
    """One hinge degree of freedom and the PD actuator that drives it."""

    suffix: str
    """Name suffix, e.g. ``"x"`` for ``right_shoulder_x``; empty for single-hinge joints."""
    axis: tuple[float, float, float]
    """Axis in the body frame."""
    range_deg: tuple[float, float]
    """Joint range in degrees (right side or midline; the left side is mirrored)."""
    kp: float
    """PD stiffness, N·m/rad."""
    kd: float
    """PD damping, N·m·s/rad."""
    torque: float
    """Actuator torque limit, N·m."""
    armature: float
    """Reflected rotor inertia added to the joint, kg·m²."""


_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def _three(ranges: dict[str, tuple[float, float]], kp: float, kd: float, torque: float, armature: float):
    """Three hinges in the dict's order (the order MuJoCo composes them: intrinsic rotations)."""
    return tuple(HingeSpec(s, _AXES[s], r, kp, kd, torque, armature) for s, r in ranges.items())


# Joint tables. Ranges for the right side; signs follow the axis conventions in the module docstring
# (right-arm abduction is a negative x rotation, shoulder flexion a negative y rotation, ...).
ABDOMEN = _three({"x": (-35, 35), "y": (-30, 60), "z": (-45, 45)}, 600, 60, 125, 0.025)
NECK = _three({"x": (-40, 40), "y": (-50, 60), "z": (-80, 80)}, 50, 5, 20, 0.017)
# The shoulder composes flexion (y), then abduction (x) in the flexed frame, then twist (z): its
# gimbal singularity (x = ±90°) is the arm straight out to the side, not the arm pointing forward
# as with an x-y-z order. Right side: flexion is negative y, abduction negative x.
SHOULDER = _three({"y": (-180, 60), "x": (-120, 40), "z": (-90, 90)}, 200, 20, 70, 0.02)
ELBOW = (HingeSpec("", (0.0, -1.0, 0.0), (0, 150), 150, 15, 60, 0.015),)
WRIST = (
    HingeSpec("x", (1.0, 0.0, 0.0), (-70, 80), 40, 4, 15, 0.005),  # flexion towards the palm (+)
    HingeSpec("y", (0.0, 1.0, 0.0), (-20, 30), 40, 4, 15, 0.005),  # radial (−) / ulnar (+) deviation
)
HIP = _three({"x": (-45, 20), "y": (-120, 20), "z": (-40, 40)}, 300, 30, 125, 0.02)
KNEE = (HingeSpec("", (0.0, 1.0, 0.0), (0, 150), 300, 30, 100, 0.02),)
ANKLE = (
    HingeSpec("y", (0.0, 1.0, 0.0), (-30, 50), 200, 20, 50, 0.01),  # plantar flexion (+)
    HingeSpec("x", (1.0, 0.0, 0.0), (-25, 25), 200, 20, 50, 0.01),
)

# Segment masses, kg (Winter's fractions of 65 kg).
MASS = {
    "pelvis": 10.0, "torso": 22.0, "head": 5.3, "upper_arm": 1.8, "lower_arm": 1.05, "hand": 0.4,
    "thigh": 6.5, "shin": 3.0, "foot": 0.95,
}

# Keypoints: names of sites added to the model; the clip format stores their world positions.
MIDLINE_KEYPOINTS = ("pelvis", "spine", "chest", "neck", "head", "eyes")
SIDE_KEYPOINTS_UPPER = ("shoulder", "elbow", "wrist", "index_tip")
SIDE_KEYPOINTS_LOWER = ("hip", "knee", "ankle", "toe")
SIDES = ("right", "left")


def keypoint_names(embodiment: str = "full_body") -> tuple[str, ...]:
    """Keypoint (site) names of an embodiment, in the order the clip format stores them."""
    _check_embodiment(embodiment)
    sides = SIDE_KEYPOINTS_UPPER + (SIDE_KEYPOINTS_LOWER if embodiment == "full_body" else ())
    return MIDLINE_KEYPOINTS + tuple(f"{side}_{k}" for side in SIDES for k in sides)


def _check_embodiment(embodiment: str) -> None:
    if embodiment not in EMBODIMENTS:
        raise ValueError(f"unknown embodiment {embodiment!r}; expected one of {EMBODIMENTS}")


def _reflect(v, side: str) -> list[float]:
    """Right-side coordinates → the given side (reflection y → −y for the left)."""
    x, y, z = v
    return [x, -y if side == "left" else y, z]


def _add_hinges(body, prefix: str, hinges: tuple[HingeSpec, ...], side: str | None, actuated: list) -> None:
    for h in hinges:
        name = f"{prefix}_{h.suffix}" if h.suffix else prefix
        lo, hi = h.range_deg
        # Reflection y → −y maps a rotation by θ about x or z to one by −θ (about y: unchanged),
        # so the left side's x/z ranges are the right side's, negated and swapped.
        if side == "left" and h.axis[1] == 0.0:
            lo, hi = -hi, -lo
        body.add_joint(
            name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(h.axis),
            range=[math.radians(lo), math.radians(hi)], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            armature=h.armature, stiffness=0.0, damping=0.0,
        )
        actuated.append((name, h))


def _capsule(body, a, b, radius: float, mass: float, side: str | None = None, **kw) -> None:
    s = side or "right"
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=_reflect(a, s) + _reflect(b, s),
                  size=[radius, 0, 0], mass=mass, **kw)


def _site(body, name: str, pos, side: str | None = None) -> None:
    body.add_site(name=name, pos=_reflect(pos, side or "right"), size=[0.012, 0, 0])


def _add_arm(torso, side: str, actuated: list) -> None:
    upper = torso.add_body(name=f"{side}_upper_arm", pos=_reflect((-0.01, -0.185, 0.365), side))
    _add_hinges(upper, f"{side}_shoulder", SHOULDER, side, actuated)
    _site(upper, f"{side}_shoulder", (0, 0, 0), side)
    _capsule(upper, (0, 0, -0.03), (0, 0, -0.27), 0.045, MASS["upper_arm"], side)

    lower = upper.add_body(name=f"{side}_lower_arm", pos=[0, 0, -0.30])
    _add_hinges(lower, f"{side}_elbow", ELBOW, side, actuated)
    _site(lower, f"{side}_elbow", (0, 0, 0), side)
    _capsule(lower, (0, 0, -0.02), (0, 0, -0.23), 0.037, MASS["lower_arm"], side)

    hand = lower.add_body(name=f"{side}_hand", pos=[0, 0, -0.25])
    _add_hinges(hand, f"{side}_wrist", WRIST, side, actuated)
    _site(hand, f"{side}_wrist", (0, 0, 0), side)
    # Palm in the x–z plane (it faces the thigh at q = 0), the extended index finger on its radial
    # (front) edge: the pointing handshape, fixed.
    hand.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.0, 0.0, -0.05], size=[0.042, 0.014, 0.045],
                  mass=MASS["hand"] * 0.8)
    _capsule(hand, (0.025, 0, -0.095), (0.025, 0, -0.172), 0.009, MASS["hand"] * 0.2, side)
    _site(hand, f"{side}_index_tip", (0.025, 0, -0.181), side)


def _add_leg(pelvis, side: str, actuated: list) -> None:
    thigh = pelvis.add_body(name=f"{side}_thigh", pos=_reflect((0, -0.09, -0.05), side))
    _add_hinges(thigh, f"{side}_hip", HIP, side, actuated)
    _site(thigh, f"{side}_hip", (0, 0, 0), side)
    _capsule(thigh, (0, 0, -0.03), (0, 0, -0.38), 0.065, MASS["thigh"], side)

    shin = thigh.add_body(name=f"{side}_shin", pos=[0, 0, -0.41])
    _add_hinges(shin, f"{side}_knee", KNEE, side, actuated)
    _site(shin, f"{side}_knee", (0, 0, 0), side)
    _capsule(shin, (0, 0, -0.03), (0, 0, -0.38), 0.05, MASS["shin"], side)

    foot = shin.add_body(name=f"{side}_foot", pos=[0, 0, -0.42])
    _add_hinges(foot, f"{side}_ankle", ANKLE, side, actuated)
    _site(foot, f"{side}_ankle", (0, 0, 0), side)
    foot.add_geom(name=f"{side}_foot", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.05, 0, -0.045],
                  size=[0.12, 0.045, 0.03], mass=MASS["foot"], contype=1, conaffinity=0)
    _site(foot, f"{side}_toe", (0.17, 0, -0.06), side)


def build_spec(embodiment: str = "upper_body") -> mujoco.MjSpec:
    """Build the humanoid as an editable ``MjSpec`` (compile it with ``.compile()``)."""
    _check_embodiment(embodiment)
    full = embodiment == "full_body"
    spec = mujoco.MjSpec()
    spec.modelname = f"pointing_humanoid_{embodiment}"
    spec.compiler.degree = False
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # Self-collisions are off: body geoms have contype 1 / conaffinity 0, the floor 0 / 1, so only
    # body–floor pairs are tested (the full body), and the welded upper body tests none at all.
    spec.default.geom.contype = 1 if full else 0
    spec.default.geom.conaffinity = 0
    spec.default.geom.condim = 3
    spec.default.geom.rgba = [0.75, 0.62, 0.5, 1.0]
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720

    world = spec.worldbody
    world.add_light(name="key", pos=[1.5, -1.5, 3.5], dir=[-0.4, 0.4, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    if full:
        world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[10, 10, 0.1],
                       contype=0, conaffinity=1, rgba=[0.85, 0.85, 0.82, 1.0])
    world.add_camera(name="front", pos=[3.2, -1.6, 1.55], xyaxes=[0.447, 0.894, 0, -0.12, 0.06, 0.99])

    actuated: list[tuple[str, HingeSpec]] = []
    pelvis = world.add_body(name="pelvis", pos=[0, 0, PELVIS_HEIGHT])
    if full:
        pelvis.add_freejoint(name="root")
    _site(pelvis, "pelvis", (0, 0, 0))
    _capsule(pelvis, (0, -0.075, 0), (0, 0.075, 0), 0.09, MASS["pelvis"])

    torso = pelvis.add_body(name="torso", pos=[0, 0, 0.08])
    _add_hinges(torso, "abdomen", ABDOMEN, None, actuated)
    _site(torso, "spine", (0, 0, 0))
    _site(torso, "chest", (0, 0, 0.25))
    _capsule(torso, (0, 0, 0.02), (0, 0, 0.17), 0.10, MASS["torso"] * 0.45)
    _capsule(torso, (-0.01, -0.08, 0.26), (-0.01, 0.08, 0.26), 0.11, MASS["torso"] * 0.55)

    head = torso.add_body(name="head", pos=[0, 0, 0.43])
    _add_hinges(head, "neck", NECK, None, actuated)
    _site(head, "neck", (0, 0, 0))
    _site(head, "head", (0.01, 0, 0.135))
    _site(head, "eyes", (0.085, 0, 0.12))  # cyclopean eye, the origin of the eye–fingertip ray
    head.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[0.01, 0, 0.135], size=[0.1, 0, 0], mass=MASS["head"])
    _capsule(head, (0, 0, -0.03), (0, 0, 0.05), 0.045, 0.001)

    for side in SIDES:
        _add_arm(torso, side, actuated)
    if full:
        for side in SIDES:
            _add_leg(pelvis, side, actuated)

    for name, h in actuated:
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        # PD position servo: force = kp (ctrl − q) − kd q̇, clamped to ±torque (MuJoCo "position").
        act.set_to_position(kp=h.kp, kv=h.kd)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-h.torque, h.torque]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    return spec


def build_model(embodiment: str = "upper_body") -> mujoco.MjModel:
    """A fresh compiled ``MjModel`` of the embodiment (a new object each call, ~ms)."""
    return build_spec(embodiment).compile()


def model_xml(embodiment: str = "upper_body") -> str:
    """MJCF text of the embodiment (for viewers and inspection; numbers rounded by MuJoCo's writer)."""
    spec = build_spec(embodiment)
    spec.compile()
    return spec.to_xml()


def hinge_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """Names of the hinge joints in qpos order."""
    return tuple(
        model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    )


def hinge_qpos_indices(model: mujoco.MjModel, names) -> np.ndarray:
    """qpos addresses of the named hinges, (len(names),) int."""
    return np.array([model.jnt_qposadr[model.joint(n).id] for n in names], dtype=np.int64)


def site_ids(model: mujoco.MjModel, names) -> np.ndarray:
    """Site ids of the named keypoints, (len(names),) int."""
    return np.array([model.site(n).id for n in names], dtype=np.int64)


def standing_qpos(model: mujoco.MjModel) -> np.ndarray:
    """The q = 0 stance (root at standing height, identity orientation), (nq,)."""
    return model.qpos0.copy()
