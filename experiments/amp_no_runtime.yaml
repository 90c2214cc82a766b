# AMP base without the run-time (phase) input: the paper's ablation "AMP base no runtime".
name: amp_no_runtime
clusters: 1
env:
  phase_input: false
algorithm:
  amp_cfg:
    discriminator: mlp
