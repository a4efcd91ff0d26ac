# IFQL on OGBench single-task manipulation (rl-baselines3-zoo format: key = env id).
# Pixel tasks: the paper's 25 visual tasks (500K updates, evaluation every 100K over 50 episodes).
# State tasks: the same 25 tasks with state observations (1M updates).
# Per-family values from the reference command lines of the visual tasks: cube-single num_samples 32 (FQL code
# README), cube-double gamma 0.995 (Value Flows code README), scene and puzzle-3x3 the agent's defaults; puzzle-4x4
# has no command and takes the defaults (expectile 0.9, num_samples 32, flow_steps 10, gamma 0.99). The state
# tasks copy the visual values by family, cube-double's gamma 0.995 included (their READMEs defer to tables of
# the FQL paper that are not in these sources).
# Runner keys (read by benchmarks.run, not passed to the algorithm): see benchmarks/common.py RUNNER_DEFAULTS.

visual-cube-single-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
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
  expectile: 0.9
  num_samples: 32
  flow_steps: 10
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50
