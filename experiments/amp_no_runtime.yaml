# AMP base without the run-time (phase) input: the paper's ablation "AMP base no runtime".
name: amp_no_runtime
iterations: 650             # per policy: ~2.7 M samples, ~4 min on 2 cores (docs/learner.md)
clusters: 1
env:
  phase_input: false
algorithm:
  amp_cfg:
    task_reward_weight: 0.7   # ours; the paper's 0.5 / 0.5 trades accuracy for style on our data (docs/learner.md)
    style_reward_weight: 0.3
    discriminator: mlp
