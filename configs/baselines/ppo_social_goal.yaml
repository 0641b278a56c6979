# PPO that observes USAN's perceived social goal (`social_goal: true`: usan_gym.agents.social_goal_feature),
# trained on the two join tasks drawn per episode (the mixed env restricted by `env_kwargs.scenarios`):
#   usan-gym train --algo ppo --env usan/MixedContext-v0 --config configs/baselines/ppo_social_goal.yaml \
#       --name ppo_social_goal --no-image
# Same keys and validation as configs/baselines/ppo.yaml.
default:
  policy: MultiInputPolicy
  n_timesteps: 150000     # the shipped run: its training episodes succeeded every time from about 100k steps
  n_envs: 4
  n_steps: 512            # per env: 2048 steps per rollout with 4 envs
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: true         # VecNormalize: rewards only (the extractor scales its inputs itself)
  norm_obs_keys: []
  norm_reward: true
  social_goal: true
  scenario_overrides:     # a 91-beam laser (every 3rd beam of the default 271), as the PPO mixed run
    sensors: {laser: {beams: 91}}
  env_kwargs:
    scenarios: [join_group, join_queue]
  eval_freq: 50000
  eval_episodes: 10
  checkpoint_freq: 50000
  final_eval_episodes: 60
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -0.5
    features_extractor_kwargs: {features_dim: 128, row_dim: 32}
