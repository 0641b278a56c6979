# PPO hyperparameters for `usan-gym train --algo ppo` (rl-zoo style: one entry per env id, merged over
# `default`). Keys: the arguments of stable_baselines3.PPO plus n_timesteps, n_envs, observe,
# scenario_overrides, normalize / norm_obs_keys / norm_reward / clip_obs (VecNormalize), eval_freq,
# eval_episodes, checkpoint_freq (env steps, all envs together), final_eval_episodes. learning_rate and
# clip_range may be rl-zoo linear schedules, `lin_3e-4`: from 3e-4 at the run's start to 0 at its end (a
# --resume run trains with this file's values, so a stopped run can continue under a schedule). Validated by the
# models of usan_gym/training/hyperparameters.py: an unknown or badly typed key is an error naming the field
# and this file.
default:
  policy: MultiInputPolicy
  n_timesteps: 200000
  n_envs: 2
  n_steps: 512            # per env: 1024 steps per rollout with 2 envs
  batch_size: 128
  n_epochs: 5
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
  eval_freq: 20000
  eval_episodes: 5
  checkpoint_freq: 50000
  final_eval_episodes: 30
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -0.5
    features_extractor_kwargs: {features_dim: 128, row_dim: 32}
usan/Hallway-v0:
  n_timesteps: 120000     # the shipped ppo_hallway run (about 13 min on 2 busy cores)
usan/MixedContext-v0:
  # The shipped ppo_mixed_context run: 2M env steps, 4 subprocess envs, rl-zoo-style rollouts of 2048
  # steps, 10 epochs of minibatch 256; checkpoints every 100k steps (--resume continues a stopped run).
  n_timesteps: 2000000
  n_envs: 4
  scenario_overrides:     # a 91-beam laser over the same 270 deg (every 3rd beam of the default 271): the ray
    sensors: {laser: {beams: 91}}   # cast is most of an env step; the agent subsamples the full scan alike
  n_steps: 512            # per env: 2048 steps per rollout with 4 envs
  batch_size: 256
  n_epochs: 10
  learning_rate: lin_3e-4  # decays to 0 at 2M: under a constant 3e-4 the run collapsed after 1.2M steps
  eval_freq: 100000
  eval_episodes: 10
  checkpoint_freq: 100000
  final_eval_episodes: 60
  policy_kwargs:          # the scan as 13 sector minima (cheaper updates than the convolutions)
    features_extractor_kwargs: {features_dim: 128, row_dim: 32, scan_sectors: 13}
