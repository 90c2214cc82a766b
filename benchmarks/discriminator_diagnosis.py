"""Why does the discriminator saturate? Fixed policy and expert transitions, fresh discriminators.

Rolls a trained policy out *stochastically* (as in training: its own action noise, resets and all)
for ``--steps`` control steps of ``--envs`` environments, takes as many expert pairs from the task's
clips, and then

1. per feature of φ(s_t): the policy/expert std ratio and the single-feature ROC AUC (how well that
   feature alone separates the sets; 0.5 = not at all), the most separating ones listed;
2. trains fresh discriminators (the learner's own ``make_discriminator`` and ``discriminator_loss``,
   the task's AMP config) for ``--disc-steps`` steps on 80 % of the pairs and reports their accuracy
   on the held-out 20 %, for variants: the config as trained; feature groups removed (joint
   velocities, trunk and neck hinges, key positions); a larger gradient penalty; Gaussian noise on
   the normalised inputs (``amp_cfg.input_noise``).

A variant whose held-out accuracy is far below the others' names the tell.

    python benchmarks/discriminator_diagnosis.py --run experiments/policies/amp_pfnn_8/Pointing-K8-Cluster3-v0 \\
        [--envs 256] [--steps 150] [--disc-steps 300] [--out benchmarks/results/disc_diagnosis.json]
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import dataclasses
import io
import json
import sys
from pathlib import Path

import numpy as np
import torch


def collect(run: Path, envs: int, steps: int, seed: int):
    """(policy pairs (n, 2F), phases (n,)), (expert pairs, phases), env."""
    import yaml
    from rsl_rl.runners import OnPolicyRunner

    from pointing_task.evaluation.policy import policy_checkpoint, task_env

    config = yaml.safe_load((run / "config.yaml").read_text())
    env = task_env(run, envs)
    env.seed(seed)
    with contextlib.redirect_stdout(io.StringIO()):
        runner = OnPolicyRunner(env, copy.deepcopy(config["train_cfg"]), log_dir=None, device="cpu")
    runner.load(str(policy_checkpoint(run)), load_cfg={"actor": True, "discriminator": False})
    actor = runner.alg.actor
    obs = env.get_observations()
    pairs, phases = [], []
    with torch.inference_mode():
        for _ in range(steps):
            obs, _, _, extras = env.step(actor(obs, stochastic_output=True))
            pairs.append(extras["amp_obs"].clone())
            phases.append(extras["amp_phase"].clone())
    policy = (torch.cat(pairs), torch.cat(phases))
    expert = env.sample_expert_amp(len(policy[0]))
    return policy, expert, env, config


def feature_table(policy: torch.Tensor, expert: torch.Tensor, names) -> list[dict]:
    from sklearn.metrics import roc_auc_score

    f = len(names)
    p, e = policy[:, :f].numpy(), expert[:, :f].numpy()
    labels = np.r_[np.zeros(len(p)), np.ones(len(e))]
    rows = []
    for j, name in enumerate(names):
        column = np.r_[p[:, j], e[:, j]]
        if np.ptp(column) == 0:
            continue
        auc = roc_auc_score(labels, column)
        rows.append({"feature": name, "auc": float(max(auc, 1 - auc)),
                     "std_policy": float(p[:, j].std()), "std_expert": float(e[:, j].std()),
                     "std_ratio": float(p[:, j].std() / max(e[:, j].std(), 1e-9))})
    return sorted(rows, key=lambda r: -r["auc"])


def train_discriminator(cfg, policy, expert, keep: np.ndarray, steps: int, seed: int) -> dict:
    """Held-out accuracy of a fresh discriminator on the kept input columns."""
    from rsl_rl.modules.normalization import EmpiricalNormalization

    from rsl_amp import discriminator_loss, make_discriminator

    torch.manual_seed(seed)
    cols = torch.from_numpy(np.concatenate([keep + j * cfg.amp_dim for j in range(cfg.amp_steps)]))
    (px, pp), (ex, ep) = policy, expert
    px, ex = px[:, cols], ex[:, cols]
    cfg = dataclasses.replace(cfg, amp_dim=len(keep))
    disc = make_discriminator(cfg)
    norm = EmpiricalNormalization(cfg.amp_steps * len(keep))
    optimizer = torch.optim.Adam(disc.parameters(), lr=cfg.learning_rate)
    n = len(px)
    split = int(0.8 * n)
    order_p, order_e = torch.randperm(n), torch.randperm(len(ex))
    train_p, test_p = order_p[:split], order_p[split:]
    train_e, test_e = order_e[:split], order_e[split:]
    for _ in range(steps):
        i = train_p[torch.randint(0, split, (cfg.batch_size,))]
        j = train_e[torch.randint(0, split, (cfg.batch_size,))]
        norm.train()
        norm.update(torch.cat([px[i], ex[j]]))
        norm.eval()
        total, _ = discriminator_loss(disc, cfg, norm(px[i]), pp[i], norm(ex[j]), ep[j])
        optimizer.zero_grad()
        total.backward()
        optimizer.step()
    with torch.no_grad():
        dp, de = disc(norm(px[test_p]), pp[test_p]), disc(norm(ex[test_e]), ep[test_e])
    return {"acc_policy": float((dp < 0).float().mean()), "acc_expert": float((de > 0).float().mean()),
            "logit_policy": float(dp.mean()), "logit_expert": float(de.mean())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", default="experiments/policies/amp_pfnn_8/Pointing-K8-Cluster3-v0",
                        help="a trained task folder (config.yaml and policy.pt or model_*.pt)")
    parser.add_argument("--envs", type=int, default=256)
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--disc-steps", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    from motions.features import amp_feature_names
    from rsl_amp import AMPConfig

    policy, expert, env, config = collect(Path(args.run), args.envs, args.steps, args.seed)
    names = amp_feature_names(env.library.joint_names, env.library.key_names)
    features = feature_table(policy[0], expert[0], names)
    cfg = AMPConfig.from_dict({**config["train_cfg"]["algorithm"].get("amp_cfg", {}), "amp_dim": env.amp_dim,
                                "amp_steps": env.amp_steps})
    every = np.arange(len(names))
    group = lambda test: np.array([i for i, n in enumerate(names) if not test(n)])  # noqa: E731
    variants = {
        "as trained": (cfg, every),
        "no joint velocities": (cfg, group(lambda n: n.startswith("qd_"))),
        "no trunk/neck hinges": (cfg, group(lambda n: "abdomen" in n or "neck" in n)),
        "no key positions": (cfg, group(lambda n: n.split("_")[0] in ("head", "right", "left")
                                        and not n.startswith(("q_", "qd_")))),
        "grad penalty 50": (dataclasses.replace(cfg, grad_penalty=50.0), every),
        "input noise 0.5": (dataclasses.replace(cfg, input_noise=0.5), every),
        "input noise 1.0": (dataclasses.replace(cfg, input_noise=1.0), every),
    }
    results = {}
    for name, (c, keep) in variants.items():
        results[name] = train_discriminator(c, policy, expert, keep, args.disc_steps, args.seed)
        print(f"{name:24s} held-out acc policy {results[name]['acc_policy']:.3f} expert "
              f"{results[name]['acc_expert']:.3f}  logits {results[name]['logit_policy']:+.2f} / "
              f"{results[name]['logit_expert']:+.2f}", flush=True)
    print("\nmost separating features (single-feature AUC, std policy / expert):")
    for r in features[:12]:
        print(f"  {r['feature']:24s} AUC {r['auc']:.3f}  std {r['std_policy']:.4f} / {r['std_expert']:.4f}")
    ratio = np.median([r["std_ratio"] for r in features])
    print(f"median std ratio policy/expert over features: {ratio:.2f}")
    if args.out:
        from motions.clip import atomic_write_bytes

        out = {"run": args.run, "pairs": int(len(policy[0])), "disc_steps": args.disc_steps, "variants": results,
               "median_std_ratio": float(ratio), "features": features}
        atomic_write_bytes(Path(args.out), (json.dumps(out, indent=1) + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
