# FBRAC on OGBench single-task manipulation (rl-baselines3-zoo format: key = env id).
# Pixel tasks: the paper's 25 visual tasks (500K updates, evaluation every 100K over 50 episodes).
# State tasks: the same 25 tasks with state observations (1M updates).
# alpha (weight of the BC flow-matching term, not of the Q term) per family, from the reference command lines
# of the visual tasks (Value Flows code README): cube-double 100 with gamma 0.995, scene 100, puzzle-3x3 100;
# visual cube-single and puzzle-4x4 have no command and take the agent's default, 10. The state tasks take the
# same alpha by family (their READMEs defer to tables of the FQL paper that are not in these sources), with
# gamma 0.99. Everything else is the agent's default (10 Euler steps, q_agg mean, no Q normalisation).
# Runner keys (read by benchmarks.run, not passed to the algorithm): see benchmarks/common.py RUNNER_DEFAULTS.

visual-cube-single-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-single-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

cube-double-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

scene-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task1-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task2-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task3-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task4-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50

puzzle-3x3-singletask-task5-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 100.0
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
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
  n_critics: 2
  flow_steps: 10
  q_agg: mean
  normalize_q_loss: false
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50
