# CPU configuration for IQN: cube-single task2 with 3 x 256 networks, 30K updates on a generated
# 100-episode play dataset (the side-by-side settings of docs/algorithms.md's reference comparison).
# IQN is the costliest update of the package on a CPU: its TD target scores 16 flow samples x 16 taus per
# next state (65,536 rows of the critic per batch of 256), about 1 update/s at 3 x 256 on one core.

cube-single-singletask-task2-v0:
  n_timesteps: 30000
  policy: MlpPolicy
  precision: fp32  # as the CFQL/FQL runs: the numerics do not depend on the CPU's bf16 units
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  dataset_episodes: 100
  dataset_episode_length: 1001
  eval_freq: 5000
  n_eval_episodes: 20
  n_eval_envs: 10
