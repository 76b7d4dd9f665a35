# Training profiles of the climb task (the format of agilequad's hyperparams/ppo.yml).
default:
  n_timesteps: 400_000
  n_envs: 64
  policy: agilequad.training.policy:BoundedMeanPolicy
  learning_rate: 1.0e-3
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  normalize: true
  reward_variant: default
  policy_kwargs: {log_std_init: -1.0, net_arch: [64, 64]}
  eval_freq: 50_000
  eval_episodes: 20
  checkpoint_freq: 100_000
