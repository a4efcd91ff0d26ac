# IQN on OGBench single-task manipulation (rl-baselines3-zoo format: key = env id).
# Pixel tasks: the paper's 25 visual tasks (500K updates, evaluation every 100K over 50 episodes).
# State tasks: the same 25 tasks with state observations (1M updates).
# Per family, from the Value Flows code README's IQN commands: visual scene kappa 0.95, visual puzzle-3x3
# kappa 0.8, visual cube-double the agent's default; state cube-double gamma 0.995, state puzzle-3x3
# gamma 0.995 and kappa 0.8, state puzzle-4x4 kappa 0.95, state scene kappa 0.95. Every other task (visual
# cube-single and puzzle-4x4, state cube-single: no command) takes the agent's defaults: kappa 0.9 (the Huber
# threshold of the quantile loss), gamma 0.99. IQN(kappa="auto") picks the same kappa by family.
# Runner keys (read by benchmarks.run, not passed to the algorithm): see benchmarks/common.py RUNNER_DEFAULTS.

visual-cube-single-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.99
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.99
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.99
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.99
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.99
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.9
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  kappa: 0.8
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.995
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-4x4-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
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
  kappa: 0.95
  quantile_agg: mean
  num_quantiles: 16
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50
