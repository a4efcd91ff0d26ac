# CPU version of the offline-to-online protocol (python -m benchmarks.run --algo fql --conf o2o_cpu): the same
# curve shape on a state task within about an hour on 2 CPU cores. cube-single task2 with state observations,
# 3 x 256 networks with the compiled update, 20K offline updates on the 100-episode CPU dataset, then 10K online
# environment steps (one update each, the offline data kept in the replay mix, the FQL objective as the paper uses
# on cube tasks), evaluation every 5K steps over 20 episodes across both phases.

cube-single-singletask-task2-v0:
  n_timesteps: 20000
  online_timesteps: 10000
  online_objective: fql
  buffer_size: 100000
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
