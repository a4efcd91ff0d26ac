# Causal Value Flows on OGBench single-task manipulation (rl-baselines3-zoo format: key = env id).
# Pixel tasks: the paper's 25 visual tasks (500K updates, evaluation every 100K over 50 episodes).
# State tasks: the same 25 tasks with state observations (1M updates, as the Value Flows code).
# Per family, from the Value Flows code README's commands: visual cube-double gamma 0.995, visual scene
# ret_agg min, visual puzzle-3x3 bcfm_lambda 0.3 and ret_agg min; state cube-double gamma 0.995 and
# confidence_weight_temp (c) 3, state puzzle-3x3 bcfm_lambda 0.5 and ret_agg min, state puzzle-4x4 bcfm_lambda 3,
# c 100 and q_agg min, state scene ret_agg min. Every other task (cube-single, visual puzzle-4x4: no command)
# takes the agent's defaults: alpha 10, lambda_B = lambda_D = 1, c 0.3, ret_agg = q_agg = mean, 16 samples,
# 10 flow steps, gamma 0.99. Acting: rejection sampling offline (policy_extraction 'auto').
# Causal Value Flows (the CFQL paper's appendix): the same values, plus CFQL's discriminator defaults
# (disc_coef 1 with its decay, 15 on visual-cube-double task1 as CFQL's; n_critics 2) and the causal
# value in the one-step policy's Q term and in rejection sampling's scores (causal_in 'actor+acting').
# Runner keys (read by benchmarks.run, not passed to the algorithm): see benchmarks/common.py RUNNER_DEFAULTS.

visual-cube-single-singletask-task1-v0:
  n_timesteps: !!float 5e5
  policy: CnnPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 15
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.3
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.3
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.3
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.3
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.3
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 3.0
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 3.0
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 3.0
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 3.0
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 3.0
  ret_agg: mean
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 1.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.5
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.5
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.5
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.5
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 0.5
  dcfm_lambda: 1.0
  confidence_weight_temp: 0.3
  ret_agg: min
  q_agg: mean
  num_samples: 16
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 3.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 100.0
  ret_agg: mean
  q_agg: min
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 3.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 100.0
  ret_agg: mean
  q_agg: min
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 3.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 100.0
  ret_agg: mean
  q_agg: min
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 3.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 100.0
  ret_agg: mean
  q_agg: min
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
  disc_coef: 1
  causal_in: actor+acting
  alpha: 10.0
  bcfm_lambda: 3.0
  dcfm_lambda: 1.0
  confidence_weight_temp: 100.0
  ret_agg: mean
  q_agg: min
  num_samples: 16
  flow_steps: 10
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset_type: play
  eval_freq: 100000
  n_eval_episodes: 50
