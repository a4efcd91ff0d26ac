# CPU configuration for IQL: cube-single task2 with 3 x 256 networks, 30K updates on a generated
# 100-episode play dataset (the side-by-side settings of docs/algorithms.md's reference comparison).

cube-single-singletask-task2-v0:
  n_timesteps: 30000
  policy: MlpPolicy
  precision: fp32  # as the CFQL/FQL runs: the numerics do not depend on the CPU's bf16 units
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  dataset_episodes: 100
  dataset_episode_length: 1001
  eval_freq: 5000
  n_eval_episodes: 20
  n_eval_envs: 10
