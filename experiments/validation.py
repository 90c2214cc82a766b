"""Which training iteration to keep, for every learner (AMP policies and MoGlow alike): one validator
and one score. AMP training oscillates (the policy and discriminator chase each other) and MoGlow's
likelihood overfits while its samples still improve, so the last iteration is not the best one.
Every ``validate_every`` iterations (MoGlow: steps) the learner's deterministic policy (MoGlow: its
sampler, as the evaluation system runs it) performs a gesture for each of ``validation_targets`` targets drawn from the
task's own training distribution (a training clip's target plus a uniform offset in the target box,
seeded; never the evaluation grid, never a test clip), and the iteration with the best **gesture score** is kept: the
mean over gestures of r_pt × (1 + [the hand is back within 10 cm of its start at the end]) / 2. A
gesture that points but never retracts counts half its accuracy; one that retracts but never points
counts nothing. (Retraction is learned late, if at all, in a short training: the half credit still
ranks the iterations of a policy that has not learned it yet by accuracy.) A gesture whose peak wrist
speed is above :data:`PEAK_SPEED_LIMIT` × the fastest training clip's counts in proportion
(limit / peak), and one whose free arm travels more than :data:`FREE_ARM_LIMIT_M` likewise (limit /
excursion): an iteration that points by jerking the arm up or waving the other one is not kept over
a smooth, still one.

``validation_region_fraction`` (an AMP experiment key) draws that share of the targets instead
uniformly from the task's dispatch region: the test sampler's half-cylinder, restricted for a cluster
policy to the points evaluation sends it. A cluster's clip targets crowd where its clips are, and the
kept iteration of session 36's K8-1 policies pointed 6–11° off at the region's outer azimuths (the
grid's az ±80° column) while its validation read 0.62 (docs/learner.md, session 37). The pool is
seeded and its own: not the training pool's points, not the grid. Unset, the share is the training's
``env.target_region_fraction``. ``pointing revalidate RUN`` applies another validation to a finished
run's saved checkpoints (:mod:`experiments.revalidate`).
"""

from __future__ import annotations

import numpy as np

from pointing_task.evaluation.accuracy import retracted
from pointing_task.evaluation.naturalness import gesture_quality, motion_quality

PEAK_SPEED_LIMIT = 1.25
"""× the training clips' fastest peak wrist speed: above it, a validation gesture's score shrinks."""
FREE_ARM_LIMIT_M = 0.15
"""m: a free (non-pointing) wrist that travels further than this from where it started shrinks the
gesture's score in proportion (the clips' p95 is 7.5 cm, GT-NN's 8.5 cm)."""


def clips_peak_speed(clips) -> float:
    """The fastest peak wrist speed (m/s, the evaluation's measure) over clips."""
    from pointing_task.evaluation.systems import Motion

    return max(gesture_quality(Motion.from_clip(c))["peak_wrist_speed_mps"] for c in clips)


def gesture_scores(motions, targets: np.ndarray, peak_limit: float | None = None) -> dict:
    """Accuracy, structure and motion quality of gestures at their targets (the evaluation's measures:
    the median acceleration RMS, the p95 peak speed, peak acceleration and free-arm excursion, the mean high-frequency
    share, the median raise onset, hold speed and rest gap). With ``peak_limit`` (m/s), each gesture's score is scaled by min(1, peak_limit / its peak
    wrist speed) · min(1, FREE_ARM_LIMIT_M / its free arm's excursion) (module docstring)."""
    acc = [m.accuracy(t) for m, t in zip(motions, targets)]
    r = np.array([a.r_pt for a in acc])
    back = np.array([retracted(m.pointing_arm()[1]) for m in motions])
    angles = np.array([a.angle_deg for a in acc])
    per = [gesture_quality(m) for m in motions]
    quality = motion_quality(per)
    smooth = np.ones(len(motions))
    if peak_limit is not None:
        peaks = np.array([q["peak_wrist_speed_mps"] for q in per])
        free = np.array([q["free_arm_excursion_m"] for q in per])
        smooth = (np.minimum(1.0, peak_limit / np.maximum(peaks, 1e-9))
                  * np.minimum(1.0, FREE_ARM_LIMIT_M / np.maximum(free, 1e-9)))
    return {"mean_r_pt": float(r.mean()), "mean_angle_deg": float(angles.mean()),
            "median_angle_deg": float(np.median(angles)), "held_fraction": float(np.mean([a.held for a in acc])),
            "retracted_fraction": float(back.mean()), "complete_r_pt": float((r * back).mean()),
            "score": float((r * (1 + back) / 2 * smooth).mean()),
            "wrist_accel_rms_mps2": quality["wrist_accel_rms_mps2"]["median"],
            "peak_wrist_speed_p95_mps": quality["peak_wrist_speed_mps"]["p95"],
            "peak_wrist_accel_p95_mps2": quality["peak_wrist_accel_mps2"]["p95"],
            "free_arm_excursion_p95_m": quality["free_arm_excursion_m"]["p95"],
            "hold_speed_median_mps": quality["hold_speed_mps"]["median"],
            "rest_gap_median_m": quality["rest_gap_m"]["median"],
            "high_frequency_power": quality["high_frequency_power"]["mean"],
            "raise_onset_median_s": quality["raise_onset_s"]["median"]}


def validation_targets(clip_targets: np.ndarray, box_m: float, count: int, seed: int) -> np.ndarray:
    """(count, 3) targets: clip targets (cycled, shuffled) plus uniform offsets in the ``box_m`` cube."""
    rng = np.random.default_rng(seed)
    picks = clip_targets[rng.permutation(np.resize(np.arange(len(clip_targets)), count))]
    return picks + rng.uniform(-box_m / 2, box_m / 2, picks.shape)


def region_validation_targets(cfg, train_clips, count: int, seed: int) -> np.ndarray:
    """(count, 3) targets uniform in the task's dispatch region (the half-cylinder of the paper's test
    sampler, restricted for a cluster task to where evaluation sends its policy: ``validation_region_fraction``),
    drawn without replacement from a seeded pool of its own (never the training pool's points, never
    the evaluation grid)."""
    from pointing_task.env import dispatch_region_targets

    pool = dispatch_region_targets(cfg, train_clips, np.random.default_rng([seed, 16]))
    return pool[np.random.default_rng([seed, 17]).choice(len(pool), count, replace=count > len(pool))]


class GestureValidator:
    """The validation targets of a set of training clips and the score of gestures made for them.

    ``clip_targets`` are the targets the learner was trained for (an AMP policy: its task's clips;
    MoGlow: every training clip), ``box_m`` the edge of the cube around each that validation targets
    are drawn from, and ``clips`` the training clips whose fastest wrist sets the peak-speed limit."""

    def __init__(self, clip_targets: np.ndarray, box_m: float, count: int, seed: int, clips):
        self.targets = validation_targets(np.asarray(clip_targets, dtype=float), box_m, count, seed)
        self.peak_limit = PEAK_SPEED_LIMIT * clips_peak_speed(clips)

    def score(self, motions) -> dict:
        """:func:`gesture_scores` of one gesture per validation target (in their order)."""
        return gesture_scores(motions, self.targets, self.peak_limit)


class PolicyValidator(GestureValidator):
    """Scores a runner's current deterministic policy on its task's validation targets."""

    def __init__(self, task_id: str, exp: dict, count: int):
        from motions.dataset import DEFAULT_DATASET, load_dataset
        from pointing_task import make_vec_env

        self.env = make_vec_env(task_id, count, seed=exp["seed"] + 1, **exp["env"])
        clips = load_dataset(exp["env"].get("dataset") or DEFAULT_DATASET).split("train")
        super().__init__(self.env.library.targets, self.env.cfg.target_box_m, count, exp["seed"] + 1, clips)
        share = exp.get("validation_region_fraction")
        training_share = share is None  # as many as training draws from the dispatch region, from its pool
        region = int(round((self.env.cfg.target_region_fraction if training_share else share) * count))
        if region and training_share:
            pool = self.env._region_targets
            self.targets[:region] = pool[np.random.default_rng([exp["seed"] + 1, 15]).choice(len(pool), region)]
        elif region:
            self.targets[:region] = region_validation_targets(self.env.cfg, clips, region, exp["seed"] + 1)

    def __call__(self, runner) -> dict:
        from pointing_task.evaluation.policy import rollout_motions

        policy = runner.alg.get_policy()
        runner.alg.eval_mode()
        device = next(policy.parameters()).device
        if device.type != "cpu":  # the learner on a GPU, the env on the CPU: move the batch, not the model
            return self.score(rollout_motions(lambda obs: policy(obs.to(device)).cpu(), self.env, self.targets))
        return self.score(rollout_motions(policy, self.env, self.targets))


class SystemValidator(GestureValidator):
    """Scores an evaluation system (``generate(targets) -> motions``; MoGlow's sampler) on validation
    targets around every training clip's target, drawn as for the all-clips AMP task."""

    def __init__(self, train_clips, count: int, seed: int):
        from pointing_task.config import PointingEnvCfg

        super().__init__([c.target for c in train_clips], PointingEnvCfg().target_box_m, count, seed, train_clips)

    def __call__(self, system) -> dict:
        return self.score(system.generate(self.targets))
