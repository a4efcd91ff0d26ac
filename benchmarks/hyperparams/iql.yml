# IQL on OGBench single-task manipulation (rl-baselines3-zoo format: key = env id).
# Pixel tasks: the paper's 25 visual tasks (500K updates, evaluation every 100K over 50 episodes).
# State tasks: the same 25 tasks with state observations (1M updates).
# alpha (AWR temperature) per family, from the reference command lines of the visual tasks: cube-single 1
# (FQL code README), cube-double 0.3 with gamma 0.995, scene 10, puzzle-3x3 10 (Value Flows code README);
# puzzle-4x4 has no command and takes the agent's default, 10. The state tasks take the same values by family
# (their READMEs defer to tables of the FQL paper that are not in these sources), with gamma 0.99.
# Runner keys (read by benchmarks.run, not passed to the algorithm): see benchmarks/common.py RUNNER_DEFAULTS.

visual-cube-single-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-single-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-single-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-single-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-single-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-cube-double-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-scene-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-3x3-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task2-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task3-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task4-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

visual-puzzle-4x4-singletask-task5-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  frame_stack: 3
  p_aug: 0.5
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50
