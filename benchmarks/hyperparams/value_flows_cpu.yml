# CPU configuration for Value Flows: cube-single task2 with 3 x 256 networks, 30K updates on a generated
# 100-episode play dataset (the side-by-side settings of docs/algorithms.md's reference comparison).
# A Value Flows update is costly on a CPU: its TD target integrates the BC
# flow for 16 candidates per next state (4,096 rows x 10 Euler steps per batch of 256) and the target return
# fields for 10 steps twice, with a forward-mode Jacobian for the confidence weight.

cube-single-singletask-task2-v0:
  n_timesteps: 30000
  policy: MlpPolicy
  precision: fp32  # as the CFQL/FQL runs: the numerics do not depend on the CPU's bf16 units
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  dataset_episodes: 100
  dataset_episode_length: 1001
  eval_freq: 5000
  n_eval_episodes: 20
  n_eval_envs: 10
