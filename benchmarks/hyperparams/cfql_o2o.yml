# Offline-to-online protocol of the paper for CFQL (python -m benchmarks.run --algo cfql --conf o2o).
# The three tasks of its offline-to-online figure, one per family that offline training leaves unsolved:
# visual cube-single, cube-double and puzzle-4x4, each with its default task (task1, the task marked (*) in the
# paper's tables; puzzle-4x4 task1 is the one the paper reports solved after fine-tuning). 500K offline updates,
# then 500K online environment steps (one update each) with the offline data kept in the replay mix; evaluation
# every 100K steps over 50 episodes across both phases; 4 seeds in the paper (--seeds 4).
# Online objective per family, from the paper: the FQL objective on the cube tasks ("fql"); on puzzle-4x4,
# balanced sampling, half offline with CFQL's objective and half online with FQL's ("balanced").
# FQL fine-tunes with its own objective ("fql") everywhere.
# Offline hyperparameters as hyperparams/cfql.yml. The online frames are stored once each
# (sb3_cfql.data.online_buffer): 500K 64x64 RGB steps take about 6.1 GB.

visual-cube-single-singletask-task1-v0:
  n_timesteps: !!float 5e5
  online_timesteps: !!float 5e5
  online_objective: fql
  buffer_size: 500000
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  disc_coef: 1
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task1-v0:
  n_timesteps: !!float 5e5
  online_timesteps: !!float 5e5
  online_objective: fql
  buffer_size: 500000
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  disc_coef: 15
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task1-v0:
  n_timesteps: !!float 5e5
  online_timesteps: !!float 5e5
  online_objective: balanced
  buffer_size: 500000
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  disc_coef: 1
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50
