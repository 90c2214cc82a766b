"""Left–right symmetry (pointing_task.symmetry): the maps agree with the simulator."""

import numpy as np
import pytest

from motions.humanoid import hinge_names
from motions.mirror import mirror_points, mirror_qpos
from pointing_task.model import humanoid_bodies
from pointing_task.observations import CRITIC_EXTRA
from pointing_task.registry import make_vec_env
from pointing_task.symmetry import AXIAL, POLAR, action_mirror, mirror_actions, observation_mirror


def _mirror_pairs(env, k: int) -> list[tuple[int, int]]:
    """k (right-hand clip, its mirror) index pairs of the env's library."""
    clips = env.library.clips
    pairs = []
    for i, c in enumerate(clips):
        if c.hand != "right":
            continue
        j = next(j for j, d in enumerate(clips) if d.hand == "left" and d.num_frames == c.num_frames
                 and np.allclose(d.qpos, mirror_qpos(c.qpos), atol=1e-9))
        pairs.append((i, j))
        if len(pairs) == k:
            return pairs
    raise AssertionError("the dataset lacks mirrored clips")


def test_signs_of_hand_computed_vectors():
    # a reflection y → −y: a polar vector (1, 2, 3) → (1, −2, 3); an axial one → (−1, 2, −3)
    assert np.array_equal(POLAR * [1, 2, 3], [1, -2, 3]) and np.array_equal(AXIAL * [1, 2, 3], [-1, 2, -3])
    layout = [("root_height", 1), ("root_ang_vel", 3), ("hand", 1), ("phase", 1)]
    env = make_vec_env("Pointing-All-v0", 1, nthread=1)
    perm, sign = observation_mirror(layout, ["chest"], [], env.model, extra=2)
    assert perm.tolist() == list(range(8)) and sign.tolist() == [1, -1, 1, -1, -1, 1, 1, 1]
    with pytest.raises(ValueError, match="no mirror rule"):
        observation_mirror([("wind", 3)], [], [], env.model)


def test_observation_of_a_mirrored_state_is_the_mirrored_observation():
    env = make_vec_env("Pointing-All-v0", 8, seed=3, nthread=1)
    pairs = _mirror_pairs(env, 4)
    clips = np.array([i for p in pairs for i in p])
    rng = np.random.default_rng(0)
    right_targets = env.library.targets[clips[0::2]] + rng.uniform(-0.1, 0.1, size=(4, 3))
    targets = np.empty((8, 3))
    targets[0::2], targets[1::2] = right_targets, mirror_points(right_targets)
    duration = env.library.clip_duration[clips[0]]
    perm, sign = observation_mirror(env.observation_layout, humanoid_bodies(env.cfg.embodiment),
                                    hinge_names(env.model), env.model, extra=len(CRITIC_EXTRA))
    for start in (0.0, 0.45 * duration):  # at rest, and mid-raise with the clip's velocities
        obs = env.reset_to(targets, clip_ids=clips, start_time=start)["critic"].numpy().astype(np.float64)
        np.testing.assert_allclose(obs[1::2], obs[0::2][:, perm] * sign, atol=2e-5)
    # and after steps of mirrored actions, through the physics
    a = rng.uniform(-0.5, 0.5, size=(8, env.num_actions))
    aperm, asign = action_mirror(env.model)
    a[1::2] = mirror_actions(a[0::2], env._act_offset, env._act_scale, aperm, asign, 1.0)
    for _ in range(5):
        env.advance(a)
    obs = env.get_observations()["critic"].numpy().astype(np.float64)
    np.testing.assert_allclose(obs[1::2], obs[0::2][:, perm] * sign, atol=1e-4)


def test_mirror_left_shows_a_left_episode_as_the_right_one_it_mirrors():
    env = make_vec_env("Pointing-All-v0", 4, seed=3, nthread=1, mirror_left=True)
    pairs = _mirror_pairs(env, 2)
    clips = np.array([i for p in pairs for i in p])
    targets = env.library.targets[clips]
    obs = env.reset_to(targets, clip_ids=clips, start_time=0.3)
    for key in ("policy", "critic"):
        o = obs[key].numpy()
        np.testing.assert_allclose(o[1::2], o[0::2], atol=2e-5)
    # the same policy action on both: the left one moves as the mirror image of the right one
    a = np.tile(np.random.default_rng(1).uniform(-0.6, 0.6, size=(1, env.num_actions)), (4, 1))
    wrist = [env.model.site(f"{h}_wrist").id for h in ("right", "left")]
    for _ in range(6):
        env.advance(a)
    np.testing.assert_allclose(env.get_observations()["policy"].numpy()[1::2],
                               env.get_observations()["policy"].numpy()[0::2], atol=1e-4)
    pos = env.site_positions
    np.testing.assert_allclose(pos[1::2, wrist[1]], mirror_points(pos[0::2, wrist[0]]), atol=1e-5)
    # the recorded world stays real: the left clip's wrist moved, not the right one's
    assert not np.allclose(pos[1::2, wrist[1]], pos[0::2, wrist[0]], atol=1e-3)


def test_symmetric_action_map_mirrors_by_sign_and_swap():
    offset, scale = np.array([0.1, 0.1, 0.0]), np.array([2.0, 2.0, 1.0])
    perm, sign = np.array([1, 0, 2]), np.array([-1.0, -1.0, 1.0])
    a = np.array([[0.5, -0.25, 2.0]])
    # q = offset + clip(a)·scale = (1.1, −0.4, 1.0); mirrored (0.4, −1.1, 1.0); back to actions
    np.testing.assert_allclose(mirror_actions(a, offset, scale, perm, sign, 1.0), [[0.15, -0.6, 1.0]])
