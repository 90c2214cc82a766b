"""The task's MuJoCo model: the motions humanoid plus a mocap target and the observation sensors.

The policy's humanoid state is computed by MuJoCo sensors inside the (multi-threaded) physics call,
so the Python side of a step only copies one slice of ``sensordata``. Sensor order (the ``sensordata``
columns) follows :func:`pointing_task.observations.observation_layout`, preceded by the pelvis's world
position, so the policy block is ``sensordata[:, 2 : 2 + n]`` (it starts at the pelvis height):

* ``root_pos`` framepos of the pelvis (world; x, y unused), ``root_up`` framezaxis of the world in the
  pelvis frame, ``root_lin_vel`` velocimeter and ``root_ang_vel`` gyro at the pelvis site (pelvis frame);
* ``joint_pos``/``joint_vel``: jointpos/jointvel of every hinge;
* per body below the pelvis, all relative to the pelvis frame (MuJoCo ``XBODY`` frames, i.e. the body
  frames, not the inertial ones): framepos, framexaxis, framezaxis, framelinvel and frameangvel
  (velocities relative to the moving pelvis, expressed in it);
* ``target``: framepos of the mocap target relative to the pelvis.
"""

from __future__ import annotations

import mujoco

from motions.humanoid import build_spec as build_humanoid_spec
from motions.humanoid import hinge_names

TARGET_BODY = "target"
ROOT_BODY = "pelvis"
BODY_TERMS = (
    ("body_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS),
    ("body_xaxis", mujoco.mjtSensor.mjSENS_FRAMEXAXIS),
    ("body_zaxis", mujoco.mjtSensor.mjSENS_FRAMEZAXIS),
    ("body_lin_vel", mujoco.mjtSensor.mjSENS_FRAMELINVEL),
    ("body_ang_vel", mujoco.mjtSensor.mjSENS_FRAMEANGVEL),
)
POLICY_SENSOR_OFFSET = 2
"""sensordata column where the policy block starts (the pelvis z of ``root_pos``)."""


def humanoid_bodies(embodiment: str) -> tuple[str, ...]:
    """Bodies below the pelvis whose state enters the observation, in model order."""
    spec = build_humanoid_spec(embodiment)
    return tuple(b.name for b in spec.bodies if b.name not in ("world", ROOT_BODY))


def build_spec(embodiment: str = "upper_body") -> mujoco.MjSpec:
    """The task's editable spec (see the module docstring)."""
    spec = build_humanoid_spec(embodiment)
    bodies = tuple(b.name for b in spec.bodies if b.name not in ("world", ROOT_BODY))
    spec.modelname = f"pointing_task_{embodiment}"
    target = spec.worldbody.add_body(name=TARGET_BODY, mocap=True, pos=[2.0, 0.0, 1.5])
    target.add_geom(name=TARGET_BODY, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0],
                    contype=0, conaffinity=0, rgba=[0.9, 0.15, 0.1, 1.0])
    S, X = mujoco.mjtSensor, mujoco.mjtObj.mjOBJ_XBODY
    site = mujoco.mjtObj.mjOBJ_SITE

    def add(name, kind, objtype, objname, ref=None):
        kw = {"reftype": X, "refname": ref} if ref else {}
        spec.add_sensor(name=name, type=kind, objtype=objtype, objname=objname, **kw)

    add("root_pos", S.mjSENS_FRAMEPOS, X, ROOT_BODY)
    add("root_up", S.mjSENS_FRAMEZAXIS, X, "world", ROOT_BODY)
    add("root_lin_vel", S.mjSENS_VELOCIMETER, site, ROOT_BODY)
    add("root_ang_vel", S.mjSENS_GYRO, site, ROOT_BODY)
    model = spec.compile()
    hinges = hinge_names(model)
    for h in hinges:
        add(f"joint_pos/{h}", S.mjSENS_JOINTPOS, mujoco.mjtObj.mjOBJ_JOINT, h)
    for h in hinges:
        add(f"joint_vel/{h}", S.mjSENS_JOINTVEL, mujoco.mjtObj.mjOBJ_JOINT, h)
    for term, kind in BODY_TERMS:
        for b in bodies:
            add(f"{term}/{b}", kind, X, b, ROOT_BODY)
    add("target", S.mjSENS_FRAMEPOS, X, TARGET_BODY, ROOT_BODY)
    return spec


def build_model(embodiment: str = "upper_body") -> mujoco.MjModel:
    """The task's compiled model (a new object each call)."""
    return build_spec(embodiment).compile()
