# SAC hyperparameters for `usan-gym train --algo sac` (rl-zoo style: one entry per env id, merged over
# `default`). Keys: the arguments of stable_baselines3.SAC plus n_timesteps, n_envs, observe,
# scenario_overrides, normalize / norm_obs_keys / norm_reward / clip_obs (VecNormalize), eval_freq,
# eval_episodes, checkpoint_freq (env steps, all envs together), final_eval_episodes. Validated by the
# models of usan_gym/training/hyperparameters.py: an unknown or badly typed key is an error naming the field
# and this file.
default:
  policy: MultiInputPolicy
  n_timesteps: 40000
  n_envs: 2
  learning_rate: 0.0003
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 128
  tau: 0.005
  gamma: 0.99
  train_freq: 2            # vec-env steps: one gradient step per 4 env steps with 2 envs (CPU budget)
  gradient_steps: 1
  ent_coef: auto
  normalize: false
  eval_freq: 10000
  eval_episodes: 5
  checkpoint_freq: 25000
  final_eval_episodes: 30
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: relu
    features_extractor_kwargs: {features_dim: 128, row_dim: 32}
usan/Hallway-v0:
  # The shipped sac_hallway run: 300k env steps, one env, rl-zoo-style continuous-control settings
  # ([256, 256], 10k random warm-up steps, tau 0.02). One gradient step per 4 env steps, batch 128:
  # on this 2-core host one SAC gradient step at batch 256 cost 60-150 ms (five extractor passes), so
  # one per env step would have taken 5 h or more for 300k steps; the scan is read as 13 sector minima.
  n_timesteps: 300000
  n_envs: 1
  scenario_overrides:     # a 91-beam laser (every 3rd beam of the default 271), as the PPO mixed run
    sensors: {laser: {beams: 91}}
  train_freq: 4
  gradient_steps: 1
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 128
  learning_rate: 0.00073
  tau: 0.02
  eval_freq: 25000
  eval_episodes: 10
  checkpoint_freq: 50000
  final_eval_episodes: 30
  policy_kwargs:
    net_arch: [256, 256]
    activation_fn: relu
    features_extractor_kwargs: {features_dim: 128, row_dim: 32, scan_sectors: 13}
