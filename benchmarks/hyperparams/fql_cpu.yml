# CPU suite for FQL (python -m benchmarks.sweep --algos cfql fql --conf cpu --seeds 1).
# Sized for about an hour on 2 CPU cores for the whole suite (2 algos x 4 variants x 1 seed, plus generating
# two 100-episode x 1001-row datasets): 3 x 256 networks with the compiled update (torch_compile), 30K updates
# per cube-single run, where the JAX FQL reference shows learning on such data (success 0.30-0.45 at 30K), and
# 5K per cube-double run (the harder family; no success is expected at this budget). Keys with "@tag" are
# variants of the env before "@" (here: with a state confounder applied to the data and the evaluation env alike).

cube-single-singletask-task2-v0:
  n_timesteps: 30000
  policy: MlpPolicy
  torch_compile: true
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  dataset_episodes: 100
  dataset_episode_length: 1001
  eval_freq: 5000
  n_eval_episodes: 20
  n_eval_envs: 10

cube-single-singletask-task2-v0@hide-orientation:
  n_timesteps: 30000
  policy: MlpPolicy
  torch_compile: true
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  dataset_episodes: 100
  dataset_episode_length: 1001
  eval_freq: 5000
  n_eval_episodes: 20
  n_eval_envs: 10
  confounder: cube-hide-orientation

cube-double-singletask-task2-v0:
  n_timesteps: 5000
  policy: MlpPolicy
  torch_compile: true
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  dataset_episodes: 100
  dataset_episode_length: 1001
  eval_freq: 2500
  n_eval_episodes: 20
  n_eval_envs: 10

cube-double-singletask-task2-v0@hide-orientation:
  n_timesteps: 5000
  policy: MlpPolicy
  torch_compile: true
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  dataset_episodes: 100
  dataset_episode_length: 1001
  eval_freq: 2500
  n_eval_episodes: 20
  n_eval_envs: 10
  confounder:  # both cubes' orientation (quaternion + yaw cos/sin) in the 37-dim state
    type: state
    name: cube-double-hide-orientation
    hide: [22, 23, 24, 25, 26, 27, 31, 32, 33, 34, 35, 36]
