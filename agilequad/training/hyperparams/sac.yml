# SAC profiles (Stable-Baselines3's SAC, `agilequad train TASK --algo sac`): the same tasks, env
# options and curricula as the PPO profiles of hyperparams/ppo.yml, with the off-policy settings
# of rl-baselines3-zoo's continuous-control entries (a million transitions, batches of 256,
# tau 0.005, the entropy coefficient learnt) on a batch of 64 drones, 4 gradient steps per batch
# step (one update for every 16 transitions: SAC's update on two CPU cores is what limits it).
# Observations normalised, rewards not (a moving reward scale under a replay buffer of old ones
# changes what the critic was fitted to).

agilequad/Hover-v0:
  default:
    n_timesteps: 3_000_000
    n_envs: 64
    policy: MlpPolicy
    learning_rate: 1.0e-3
    buffer_size: 1_000_000
    batch_size: 256
    learning_starts: 10_000
    train_freq: 1
    gradient_steps: 4
    tau: 0.005
    gamma: 0.99
    ent_coef: auto
    normalize: true
    normalize_reward: false
    reward_variant: default
    realism: realistic
    policy_kwargs: {net_arch: [128, 128]}
    env_kwargs: {action_history: 2, error_integral: true, reward_weights: {in_tolerance: 5.0, thrust_change: -1.0}}
    curriculum:
      - {until: 1_500_000, realism: none, env_kwargs: {error_integral_radius_m: 1.0, reward_weights: {in_tolerance: 5.0}}}
      - {until: 2_250_000, realism: mild}
    eval_freq: 50_000
    eval_episodes: 100
    checkpoint_freq: 100_000

agilequad/Dive-v0:
  default:
    # The dive of the PPO profile without its speed-safety dial: the default reward, `realistic`
    # after the ideal vehicle.
    n_timesteps: 3_000_000
    n_envs: 64
    policy: MlpPolicy
    learning_rate: 1.0e-3
    buffer_size: 1_000_000
    batch_size: 256
    learning_starts: 10_000
    train_freq: 1
    gradient_steps: 4
    tau: 0.005
    gamma: 0.99
    ent_coef: auto
    normalize: true
    normalize_reward: false
    reward_variant: default
    realism: realistic
    policy_kwargs: {net_arch: [128, 128]}
    curriculum:
      - {until: 1_500_000, realism: none}
      - {until: 2_250_000, realism: mild}
    eval_freq: 50_000
    eval_episodes: 100
    checkpoint_freq: 100_000

agilequad/Track-v0:
  default:
    # The track of the PPO profile: its references and speeds, its weights, the ideal vehicle first.
    n_timesteps: 3_000_000
    n_envs: 64
    policy: MlpPolicy
    learning_rate: 1.0e-3
    buffer_size: 1_000_000
    batch_size: 256
    learning_starts: 10_000
    train_freq: 1
    gradient_steps: 4
    tau: 0.005
    gamma: 0.99
    ent_coef: auto
    normalize: true
    normalize_reward: false
    reward_variant: default
    realism: realistic
    policy_kwargs: {net_arch: [128, 128]}
    env_kwargs: {action_history: 2, speed_mps: 1.25, speed_spread_mps: 0.75,
                 reward_weights: {thrust_change: -0.2, position_error: -5.0, in_tolerance: 2.0}}
    curriculum:
      - {until: 1_500_000, realism: none, env_kwargs: {reward_weights: {thrust_change: 0.0}}}
      - {until: 2_250_000, realism: mild}
    eval_freq: 50_000
    eval_episodes: 100
    checkpoint_freq: 100_000
