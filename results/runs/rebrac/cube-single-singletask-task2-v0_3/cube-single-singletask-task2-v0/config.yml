actor_freq: 2
alpha_actor: 1.0
alpha_critic: 0.0
batch_size: 256
confounder: null
data_dir: null
dataset: null
dataset_episode_length: 1001
dataset_episodes: 100
dataset_type: play
eval_env_kwargs: null
eval_freq: 5000
gamma: 0.99
log_interval: 1000
n_critics: 2
n_eval_envs: 10
n_eval_episodes: 20
n_timesteps: 30000
online_objective: null
online_timesteps: 0
policy: MlpPolicy
policy_kwargs:
  net_arch:
  - 256
  - 256
  - 256
precision: fp32
