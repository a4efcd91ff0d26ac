# FQL on OGBench single-task manipulation (rl-baselines3-zoo format: key = env id).
# Pixel tasks: the paper's 25 visual tasks (500K updates, evaluation every 100K over 50 episodes).
# State tasks: the same 25 tasks with state observations (1M updates, as the FQL reference).
# alpha (weight of the distillation term) per family, from the FQL reference (the CFQL paper keeps it):
#   state:  cube-single 300, cube-double 300, scene 300, puzzle-3x3 1000, puzzle-4x4 1000
#   pixels: cube-single 300, cube-double 100, scene 100, puzzle-3x3 300, puzzle-4x4 300
# Runner keys (read by benchmarks.run, not passed to the algorithm): see benchmarks/common.py RUNNER_DEFAULTS.

visual-cube-single-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-single-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-single-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-single-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-single-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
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
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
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
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 300
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1000
  n_critics: 2
  batch_size: 256
  gamma: 0.99
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50
