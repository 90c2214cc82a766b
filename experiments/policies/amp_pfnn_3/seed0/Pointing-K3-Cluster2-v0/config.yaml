experiment:
  name: amp_pfnn_3
  clusters: 3
  mirror_clusters: false
  num_envs: 256
  iterations: 2000
  seed: 0
  env:
    goal_gate: cap_latch
    trim_lead_in: true
    rest_sigma_m: 0.25
    rest_after_point: true
    rest_progress: true
    phase_input: true
    action_offset: rest
    action_scale: 1.5
    action_rate_weight: 0.05
    random_start_fraction: 0.5
    mirror_left: true
    free_arm_weight: 40.0
    aim_sigma_deg: 6.0
    start_ramp_s: 0.3
    overaccel_weight: 0.001
    rest_settle_sigma_m: 0.1
    hold_still_phase: true
    pace_by_clip: true
    rest_progress_own: true
    nthread: 1
    overspeed_weight: 0.25
  runner:
    num_steps_per_env: 16
    save_interval: 50
  algorithm:
    class_name: rsl_amp:AMPPPO
    num_learning_epochs: 2
    entropy_coef: 0.0
    learning_rate: 0.0001
    amp_cfg:
      disc_steps: 1
      input_noise: 1.0
      task_reward_weight: 0.7
      style_reward_weight: 0.3
      discriminator: pfnn
    schedule: fixed
  actor:
    class_name: MLPModel
    hidden_dims:
    - 256
    - 128
    activation: elu
    obs_normalization: true
    distribution_cfg:
      class_name: GaussianDistribution
      init_std: 0.1
      learn_std: false
  critic:
    class_name: MLPModel
    hidden_dims:
    - 256
    - 128
    activation: elu
    obs_normalization: true
  update_threads: 1
  lr_final_fraction: 1.0
  action_std_final: 0.01
  input_noise_final: null
  validate_every: 50
  validation_targets: 256
  validation_region_fraction: 1.0
  init_from: null
  model: amp
task: Pointing-K3-Cluster2-v0
train_cfg:
  num_steps_per_env: 16
  save_interval: 50
  obs_groups:
    actor:
    - policy
    critic:
    - critic
  algorithm:
    class_name: rsl_amp:AMPPPO
    num_learning_epochs: 2
    entropy_coef: 0.0
    learning_rate: 0.0001
    amp_cfg:
      disc_steps: 1
      input_noise: 1.0
      task_reward_weight: 0.7
      style_reward_weight: 0.3
      discriminator: pfnn
    schedule: fixed
  actor:
    class_name: MLPModel
    hidden_dims:
    - 256
    - 128
    activation: elu
    obs_normalization: true
    distribution_cfg:
      class_name: GaussianDistribution
      init_std: 0.1
      learn_std: false
  critic:
    class_name: MLPModel
    hidden_dims:
    - 256
    - 128
    activation: elu
    obs_normalization: true
  run_name: amp_pfnn_3
env_cfg:
  embodiment: upper_body
  dataset: /work/main/motions/synthetic
  num_clusters: 3
  cluster: 2
  control_hz: 30.0
  target_box_m: 0.2
  target_region_fraction: 0.0
  phase_input: true
  segment_phase: false
  hold_still_phase: true
  hand_input: true
  mirror_left: true
  aim_input: true
  disc_target_input: false
  amp_steps: 2
  goal_gate: cap_latch
  rest_sigma_m: 0.25
  rest_after_point: true
  rest_after_raise: false
  pace_by_clip: true
  rest_progress: true
  rest_progress_own: true
  rest_settle_sigma_m: 0.1
  rest_before_raise: false
  trim_lead_in: true
  lead_in_keep_s: 0.1
  lead_in_sigma_m: 0.0
  aim_sigma_deg: 6.0
  aim_in_hold: false
  episode_margin_s: 0.5
  random_start_fraction: 0.5
  fall_height_m: 0.6
  max_joint_speed: 100.0
  action_clip: 1.0
  action_offset: rest
  action_scale: 1.5
  action_rate_weight: 0.05
  action_filter: 0.0
  start_ramp_s: 0.3
  overspeed_weight: 0.25
  overaccel_weight: 0.001
  hold_still_weight: 0.0
  hold_sag_weight: 0.0
  hold_fall_weight: 0.0
  free_arm_weight: 40.0
  nthread: 1
  seed: 0
  device: cpu
