"""Rewards of the pointing task. r_pt has one definition, in :mod:`motions.reward`; it is re-exported
here because the task layer is where users look for it."""

from motions.reward import R_PT_MAX, pointing_angle, pointing_reward, reward_from_angle, reward_to_angle_deg

__all__ = ["R_PT_MAX", "pointing_angle", "pointing_reward", "reward_from_angle", "reward_to_angle_deg"]
