"""Pointing poses by inverse kinematics (mink), with the rule people use.

People put the **fingertip on the eye–target line** (Henriques & Crawford 2002; Herbort & Kunde 2018)
rather than aiming the forearm at the target, so the forearm ray ends a few degrees off; observers who
extrapolate the arm misread the point accordingly. The solver reproduces that:

1. the index fingertip is placed (position task, highest weight) on the ray from the cyclopean eye
   through the target, at the distance where the shoulder–fingertip distance equals a chosen reach;
2. a weaker look-at task pulls the forearm ray (elbow → wrist) toward the target: its weight is the
   per-actor blend between the eye–fingertip rule (0) and a forearm-aimed point (large);
3. the index finger looks at the target (wrist), the head looks at the target (gaze);
4. a posture task keeps the rest near a reference (trunk yaw for lateral targets, slight elbow flexion);
   the other arm is frozen.

All on the welded ``upper_body`` model; the pelvis of the full body is at the same place.
"""

from __future__ import annotations

import dataclasses

import mink
import numpy as np

from motions.humanoid import build_model, hinge_names
from motions.reward import angle_between

ARM_DOF_SUFFIXES = ("shoulder_x", "shoulder_y", "shoulder_z", "elbow", "wrist_x", "wrist_y")
FINGERTIP_TOLERANCE = 1e-3  # metres; the fingertip task is met to this before the solve stops


@dataclasses.dataclass(frozen=True)
class PointingPose:
    """A solved pointing pose and how well it meets the rule."""

    qpos: np.ndarray
    """(18,) upper-body hinge angles, radians."""
    fingertip_error: float
    """Distance of the fingertip from its place on the eye–target line, metres."""
    forearm_angle_deg: float
    """Angle between wrist → target and elbow → wrist (the paper's alignment angle), degrees."""
    eye_line_angle_deg: float
    """Angle between eye → fingertip and eye → target, degrees (0 when the rule is met)."""
    iterations: int
    """IK iterations used."""


TRUNK_POSTURE_COST = 0.5
"""Posture cost of the abdomen hinges (arm hinges: 5e-3)."""
NECK_POSTURE_COST = 0.1
"""Posture cost of the neck hinges (the gaze task turns the head against it)."""


class PointingIK:
    """Solve pointing poses on the upper-body model. Not thread-safe (one MjData)."""

    def __init__(self):
        self.model = build_model("upper_body")
        self.names = hinge_names(self.model)
        self.configuration = mink.Configuration(self.model)
        self._limits = [mink.ConfigurationLimit(self.model)]

    def dof_index(self, name: str) -> int:
        return self.names.index(name)

    def _site(self, name: str) -> np.ndarray:
        return self.configuration.data.site(name).xpos.copy()

    def fingertip_goal(self, target: np.ndarray, hand: str, reach: float) -> np.ndarray:
        """Point on the eye–target ray whose distance from the shoulder is ``reach`` (m)."""
        eye = self._site("eyes")
        shoulder = self._site(f"{hand}_shoulder")
        u = target - eye
        u = u / np.linalg.norm(u)
        b = float(u @ (eye - shoulder))
        c = float((eye - shoulder) @ (eye - shoulder)) - reach**2
        disc = b * b - c
        d = -b + np.sqrt(max(disc, 0.0))
        return eye + max(d, 0.05) * u

    def aimed_start(self, target: np.ndarray, hand: str, posture: np.ndarray, reach: float) -> np.ndarray:
        """The posture with the shoulder turned to aim the arm at the fingertip goal (the IK start).

        Starting from the hanging arm lets the solver wander into a far joint-limit corner for some
        lateral targets; the closed form of the y-x-z shoulder avoids that: the arm direction is
        d = (−sin y·cos x, sin x, −cos y·cos x) in the torso frame.
        """
        q = np.asarray(posture, dtype=np.float64).copy()
        self.configuration.update(q)
        goal = self.fingertip_goal(target, hand, reach)
        torso_rotation = self.configuration.data.body("torso").xmat.reshape(3, 3)
        d = torso_rotation.T @ (goal - self._site(f"{hand}_shoulder"))
        d /= np.linalg.norm(d)
        lo, hi = self.model.jnt_range[[self.model.joint(f"{hand}_shoulder_{a}").id for a in "yx"]].T
        q[self.dof_index(f"{hand}_shoulder_y")] = np.clip(np.arctan2(-d[0], -d[2]), lo[0], hi[0])
        q[self.dof_index(f"{hand}_shoulder_x")] = np.clip(np.arcsin(np.clip(d[1], -1, 1)), lo[1], hi[1])
        return q

    def solve(
        self,
        target: np.ndarray,
        hand: str,
        posture: np.ndarray,
        reach: float = 0.68,
        forearm_weight: float = 0.05,
        max_iterations: int = 400,
    ) -> PointingPose:
        """Solve the pointing pose for a world target.

        Args:
            target: (3,) world target, metres.
            hand: ``"left"`` or ``"right"``.
            posture: (18,) reference posture (also the start and the other arm's frozen pose), radians.
            reach: shoulder → fingertip distance to place the fingertip at, metres (≤ 0.73, the arm).
            forearm_weight: cost of aiming the forearm at the target relative to the fingertip task.
            max_iterations: IK step limit.
        """
        target = np.asarray(target, dtype=np.float64)
        cfg = self.configuration
        cfg.update(self.aimed_start(target, hand, posture, reach))
        other = "left" if hand == "right" else "right"
        frozen = [self.dof_index(f"{other}_{s}") for s in ARM_DOF_SUFFIXES]

        fingertip = mink.FrameTask(f"{hand}_index_tip", "site", position_cost=1.0, orientation_cost=0.0)
        forearm = mink.LookAtTask(f"{hand}_lower_arm", "body", axis=(0.0, 0.0, -1.0), cost=forearm_weight)
        finger = mink.LookAtTask(f"{hand}_hand", "body", axis=(0.0, 0.0, -1.0), cost=0.05)
        gaze = mink.LookAtTask("head", "body", axis=(1.0, 0.0, 0.0), cost=0.2)
        # The arm is free to move (weak pull to the posture); the trunk and neck are held near the
        # reference posture, else the solver uses them to meet the fingertip and gaze goals and pins
        # them at their joint limits (found in the evaluation renders: abdomen at ±35°/±45°).
        cost = np.full(self.model.nv, 5e-3)
        cost[[self.dof_index(f"abdomen_{a}") for a in "xyz"]] = TRUNK_POSTURE_COST
        cost[[self.dof_index(f"neck_{a}") for a in "xyz"]] = NECK_POSTURE_COST
        rest = mink.PostureTask(self.model, cost=cost)
        rest.set_target(np.asarray(posture, dtype=np.float64))
        for task in (forearm, finger, gaze):
            task.set_target(target)
        freeze = mink.DofFreezingTask(self.model, dof_indices=frozen)

        it = 0
        for it in range(1, max_iterations + 1):
            # The eye moves with the head, so the fingertip's goal is refreshed every step.
            goal = self.fingertip_goal(target, hand, reach)
            fingertip.set_target(mink.SE3.from_translation(goal))
            v = mink.solve_ik(cfg, [fingertip, forearm, finger, gaze, rest], dt=0.05, solver="daqp",
                              damping=1e-4, limits=self._limits, constraints=[freeze])
            cfg.integrate_inplace(v, 0.05)
            if it > 20 and np.linalg.norm(self._site(f"{hand}_index_tip") - goal) < FINGERTIP_TOLERANCE \
                    and np.abs(v).max() < 1e-3:
                break
        goal = self.fingertip_goal(target, hand, reach)
        tip = self._site(f"{hand}_index_tip")
        elbow = self._site(f"{hand}_elbow")
        wrist = self._site(f"{hand}_wrist")
        eye = self._site("eyes")
        return PointingPose(
            qpos=cfg.q.copy(),
            fingertip_error=float(np.linalg.norm(tip - goal)),
            forearm_angle_deg=float(np.degrees(angle_between(target - wrist, wrist - elbow))),
            eye_line_angle_deg=float(np.degrees(angle_between(tip - eye, target - eye))),
            iterations=it,
        )
