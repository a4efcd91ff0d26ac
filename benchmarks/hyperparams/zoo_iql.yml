# IQL through rl-zoo3 (python -m benchmarks.zoo --algo iql --env ENV -conf benchmarks/hyperparams/zoo_iql.yml).
# The 25 state tasks of hyperparams/iql.yml with the algorithm's keys only (rl-zoo passes every key
# to the constructor); the dataset is the OGBench file of the env's family in $OGBENCH_DATA_DIR
# (default ~/.ogbench/data), relabelled for the env's task; env_wrapper reports OGBench's success as is_success for EvalCallback.
# rl-zoo's eval_freq / n_eval_episodes are command-line options (--eval-freq, --eval-episodes).
# Pixel tasks and confounders: use benchmarks.run / benchmarks.sweep.

cube-single-singletask-task1-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-single-play-singletask-task1-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

cube-single-singletask-task2-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-single-play-singletask-task2-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

cube-single-singletask-task3-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-single-play-singletask-task3-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

cube-single-singletask-task4-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-single-play-singletask-task4-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

cube-single-singletask-task5-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 1.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-single-play-singletask-task5-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

cube-double-singletask-task1-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-double-play-singletask-task1-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

cube-double-singletask-task2-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-double-play-singletask-task2-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

cube-double-singletask-task3-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-double-play-singletask-task3-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

cube-double-singletask-task4-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-double-play-singletask-task4-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

cube-double-singletask-task5-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 0.3
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: cube-double-play-singletask-task5-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

scene-singletask-task1-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: scene-play-singletask-task1-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

scene-singletask-task2-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: scene-play-singletask-task2-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

scene-singletask-task3-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: scene-play-singletask-task3-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

scene-singletask-task4-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: scene-play-singletask-task4-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

scene-singletask-task5-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: scene-play-singletask-task5-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-3x3-singletask-task1-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-3x3-play-singletask-task1-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-3x3-singletask-task2-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-3x3-play-singletask-task2-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-3x3-singletask-task3-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-3x3-play-singletask-task3-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-3x3-singletask-task4-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-3x3-play-singletask-task4-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-3x3-singletask-task5-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-3x3-play-singletask-task5-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-4x4-singletask-task1-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-4x4-play-singletask-task1-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-4x4-singletask-task2-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-4x4-play-singletask-task2-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-4x4-singletask-task3-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-4x4-play-singletask-task3-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-4x4-singletask-task4-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-4x4-play-singletask-task4-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper

puzzle-4x4-singletask-task5-v0:
  n_timesteps: !!float 1e+06
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[512, 512, 512, 512])"
  alpha: 10.0
  expectile: 0.9
  n_critics: 2
  gamma: 0.99
  batch_size: 256
  dataset: puzzle-4x4-play-singletask-task5-v0
  env_wrapper: sb3_cfql.common.env_util.IsSuccessWrapper
