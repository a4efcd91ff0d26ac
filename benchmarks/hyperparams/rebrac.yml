# ReBRAC on OGBench single-task manipulation (rl-baselines3-zoo format: key = env id).
# Pixel tasks: the paper's 25 visual tasks (500K updates, evaluation every 100K over 50 episodes).
# State tasks: the same 25 tasks with state observations (1M updates).
# (alpha_actor, alpha_critic) per family, from the reference command lines of the visual tasks: cube-single
# (1, 0) (FQL code README), cube-double (0.1, 0) with gamma 0.995, scene (0.3, 0.01), puzzle-3x3 (0.1, 0.003)
# (Value Flows code README); puzzle-4x4 has no command: (0.1, 0), the package's fallback (the agent's own
# default, (0, 0), is unregularised). The state tasks take the same values by family, with gamma 0.99.
# Runner keys (read by benchmarks.run, not passed to the algorithm): see benchmarks/common.py RUNNER_DEFAULTS.

visual-cube-single-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 1.0
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.3
  alpha_critic: 0.01
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.003
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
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
  alpha_actor: 0.1
  alpha_critic: 0.0
  actor_freq: 2
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50
