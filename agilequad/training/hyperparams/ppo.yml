# PPO hyperparameters per env id, keyed like rl-baselines3-zoo's hyperparams/ppo.yml (but nested
# by profile, so not loadable by zoo as it stands). Profiles:
#   report  - the report's setup (§4): one env, lr 3e-4, n_steps 2048, batch 64, gamma 0.99,
#             GAE lambda 0.95, no entropy bonus, the report's step budget, reward variant "report".
#   default - (every task) tuned for this simulator: many batched drones, large rollouts and batches,
#             observation/reward normalisation; what `agilequad train TASK` uses.
#   ctbr    - (dive, flip, hover) collective thrust + body rates at 50 Hz; the flip starts from a scripted teacher.
#   racer   - (slalom) any course: random courses, the next two gates and their normals observed.
# Keys other than PPO's own: n_timesteps, n_envs, normalize, reward_variant, realism, env_kwargs,
# eval_freq (env-steps), eval_episodes, checkpoint_freq (env-steps), curriculum (stages trained
# before the task itself, each up to `until` env-steps with its own reward variant / env options),
# pretrain (behaviour cloning from a scripted teacher before PPO, agilequad/training/pretrain.py).
# initial_action: hover (a new run's first mean action is the nominal vehicle's hover thrust).

agilequad/Flip-v0:
  report:
    n_timesteps: 10_000_000  # 5 M + 5 M in the report
    n_envs: 1
    policy: MlpPolicy
    learning_rate: 3.0e-4
    n_steps: 2048
    batch_size: 64
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    normalize: false
    reward_variant: report
    env_kwargs: {recover: false}
    eval_freq: 200_000
    eval_episodes: 100
    checkpoint_freq: 500_000
  default:
    n_timesteps: 20_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 1.0e-4  # the randomised stage; the stages before it train at 3e-4
    n_steps: 64
    batch_size: 4096
    n_epochs: 5
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    realism: realistic  # vehicle spread, motor lag, latency, noise, wind (docs/robustness.md)
    policy_kwargs: {log_std_init: -1.0, net_arch: [128, 128]}
    # The spin after the roll is charged by its change (`recovery_rate_change`, potential-based:
    # the episode's sum is the rate at its end) and only lightly per step: at 10 per rad/s per
    # step, braking from a fast roll cost more than the crash it avoids, and seed 4 spun on into
    # the gyro limit for the whole budget (docs/notebook/results.md).
    env_kwargs: {recover: true, reward_weights: {recovery_rate: -1.0, recovery_rate_change: -10.0}}
    # Learn the roll first (plain flip, reward "roll"), then the recovering flip on the ideal
    # vehicle, then under randomisation: from scratch the recovering flip's reward alone settles
    # on hovering, and under randomisation from the start it rolls and sinks out of the band
    # (docs/notebook/results.md, docs/robustness.md). At 3e-4 the randomised stage reached the robustness
    # bar's neighbourhood by 12.5 M steps and then collapsed again and again (14.5 M: 35 %,
    # 17.75 M: 50 % nominal); it trains at 1e-4. The roll stage ends at 1 M env-steps: the roll is
    # flown by 0.25 M; at 1.5 M it was so entrenched that the recovery took 2.75-5 M more steps
    # (2-2.75 M from 1 M), and at 0.5 M a roll barely learnt settled on hovering (docs/notebook/results.md).
    curriculum:
      - {until: 1_000_000, reward_variant: roll, env_kwargs: {recover: false}, realism: none, learning_rate: 3.0e-4}
      - {until: 8_000_000, realism: none, learning_rate: 3.0e-4}
    eval_freq: 250_000
    eval_episodes: 100
    checkpoint_freq: 500_000

  ctbr:
    # The recovering flip as a flight controller flies it: collective thrust and body rates at
    # 50 Hz into the on-board rate loop. PPO alone never found the roll in this action space
    # (six attempts, docs/notebook/results.md); a scripted teacher's flights are cloned first
    # (agilequad/training/pretrain.py), then PPO trains under randomisation from there.
    n_timesteps: 12_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 1.0e-4
    n_steps: 128
    batch_size: 8192
    n_epochs: 5
    gamma: 0.996
    gae_lambda: 0.98
    ent_coef: 0.0
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    realism: realistic
    # Exploration std 0.05 of the range (0.75 rad/s): at 0.14 (2 rad/s, the dive's) even the
    # teacher's flights never meet the recovery's 1 rad/s test.
    policy_kwargs: {log_std_init: -3.0, net_arch: [128, 128]}
    env_kwargs: {recover: true, action_mode: ctbr, control_rate_hz: 50}
    pretrain: {teacher: ctbr-flip, steps: 500_000, epochs: 10}
    eval_freq: 250_000
    eval_episodes: 100
    checkpoint_freq: 500_000

agilequad/Dive-v0:
  report:
    n_timesteps: 4_000_000
    n_envs: 1
    policy: MlpPolicy
    learning_rate: 3.0e-4
    n_steps: 2048
    batch_size: 64
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    normalize: false
    reward_variant: report
    eval_freq: 200_000
    eval_episodes: 100
    checkpoint_freq: 500_000
  default:
    n_timesteps: 24_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 3.0e-4
    n_steps: 64
    batch_size: 4096
    n_epochs: 5
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0  # 0.01 changed which seed fails, not how many (docs/notebook/results.md)
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    realism: realistic  # vehicle spread, motor lag, latency, noise, wind (docs/robustness.md)
    policy_kwargs: {log_std_init: -1.0, net_arch: [128, 128]}
    # The speed-safety dial (docs/agility.md): each drone draws its aggressiveness from U(0, 1) at
    # every reset and observes it as its last entry; its reward moves from the safe end (the
    # variant's weights) to the task's minimum-time fast end.
    env_kwargs: {aggressiveness: random}
    # Land first, with the dial's two ends alike (the fast end's time charge at the safe end's),
    # then learn the trade-off from 16 M env-steps on: the fast end from the start never learnt
    # to land at it (0 % at 10.5 M, docs/agility.md). `--init-from dive --hp curriculum=[]`
    # starts at the last stage from a pilot that lands.
    curriculum:
      - {until: 16_000_000, env_kwargs: {fast_weights: {time: -0.1}}}
    eval_freq: 250_000
    eval_episodes: 100
    checkpoint_freq: 500_000

  ctbr:
    # The dive flown as a flight controller is: collective thrust and body rates at 50 Hz into an
    # on-board rate loop at 500 Hz (docs/conventions.md); horizon in seconds as the default's.
    n_timesteps: 24_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 3.0e-4
    n_steps: 128
    batch_size: 8192
    n_epochs: 5
    gamma: 0.996
    gae_lambda: 0.98
    ent_coef: 0.0
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    realism: realistic
    # Exploration noise in rate space walks the attitude away: std 0.14 of the range (2 rad/s), not 0.37.
    policy_kwargs: {log_std_init: -2.0, net_arch: [128, 128]}
    env_kwargs: {action_mode: ctbr, control_rate_hz: 50}
    eval_freq: 500_000
    eval_episodes: 100
    checkpoint_freq: 500_000

agilequad/Slalom-v0:
  report:
    n_timesteps: 5_000_000
    n_envs: 1
    policy: MlpPolicy
    learning_rate: 3.0e-4
    n_steps: 2048
    batch_size: 64
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    normalize: false
    reward_variant: report
    eval_freq: 200_000
    eval_episodes: 100
    checkpoint_freq: 500_000
  default:
    n_timesteps: 32_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 3.0e-4
    n_steps: 64
    batch_size: 4096
    n_epochs: 5
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0  # 0.01 changed which seed fails, not how many (docs/notebook/results.md)
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    realism: realistic  # vehicle spread, motor lag, latency, noise, wind (docs/robustness.md)
    policy_kwargs: {log_std_init: -1.0, net_arch: [128, 128]}
    # Gates are also practised from above, below and beside their centre (`start_height_spread_m`,
    # `start_lateral_spread_m`), and height towards the next gate's centre is paid as it is made
    # (`height_approach`, potential-based): without them some seeds sank in the turns, arrived
    # under or beside the opening and hovered in front of the gate for good (docs/notebook/results.md).
    # The speed-safety dial (docs/agility.md): each drone draws its aggressiveness from U(0, 1) at
    # every reset and observes it as its last entry; its reward moves from the safe end (the
    # variant's weights) to the task's minimum-time fast end.
    env_kwargs:
      end_on_miss: true
      aggressiveness: random
      start_height_spread_m: 1.0
      start_lateral_spread_m: 1.0
      reward_weights: {height_approach: 10.0}
    # The course on the ideal vehicle first, then half the spread, then the real one: under
    # "realistic" from the start the pilot hovers at the start for good, and switched straight
    # from the ideal vehicle to "realistic" it unlearns gate 1 (docs/robustness.md). On the ideal
    # vehicle each episode starts on the way to a random gate, at rest or flying on from the gate
    # before (`start_gate: through`), so that every gate, and the turn out of the gate before it,
    # is practised from the first rollout: from the start only, half the seeds stopped in front of
    # gate 1 or 2; hovering halfway only, two of eight waited at gate 2 (docs/notebook/results.md). The ideal-vehicle
    # stage trains at lr 1e-3 (95 % at 2.25 and 3.75 M env-steps on seeds 0 and 1, against 7.25 and
    # 7.0 M at 3e-4); the randomised stages at 3e-4.
    # The dial's fast end (no speed cap, a time charge) is learnt from the first rollout, beside
    # the safe end: a pilot that first learnt the course under the speed cap stayed near 6 m/s when
    # fine-tuned for speed (13.65 s at the fast end), while this one flies it in 9-10 s
    # (docs/notebook/agility.md).
    curriculum:
      - {until: 9_000_000, realism: none, env_kwargs: {start_gate: through}, learning_rate: 1.0e-3}
      - {until: 13_000_000, realism: mild}
      - {until: 24_000_000}  # no change of its own: the bundled slalom was trained with this boundary
    eval_freq: 250_000
    eval_episodes: 100
    checkpoint_freq: 500_000

  racer:
    # Any course: a new random course per drone per episode (docs/conventions.md: 3-7 gates,
    # 8-20 m apart, turns up to ±60°), the next gate and the one after it observed with their
    # normals; otherwise the default's approach, with more steps for the larger task.
    n_timesteps: 52_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 3.0e-4
    n_steps: 64
    batch_size: 4096
    n_epochs: 5
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    realism: realistic
    policy_kwargs: {log_std_init: -1.0, net_arch: [128, 128]}
    # The speed-safety dial as the slalom's (docs/agility.md): its two ends alike (the speed cap,
    # no time charge) until the courses are flown under "realistic", the trade-off from 40 M on.
    # `--init-from racer --hp curriculum=[]` starts at the last stage from a racer that flies.
    env_kwargs: {end_on_miss: true, course: random, lookahead: 1, gate_normals: true, aggressiveness: random}
    curriculum:
      - {until: 18_000_000, realism: none, env_kwargs: {fast_weights: {overspeed: -5.0, time: 0.0}}}
      - {until: 26_000_000, realism: mild, env_kwargs: {fast_weights: {overspeed: -5.0, time: 0.0}}}
      - {until: 40_000_000, env_kwargs: {fast_weights: {overspeed: -5.0, time: 0.0}}}
    eval_freq: 500_000
    eval_episodes: 100
    checkpoint_freq: 500_000

agilequad/Hover-v0:
  default:
    n_timesteps: 48_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 3.0e-4  # the randomised stage; the ideal-vehicle stage trains at 1e-3
    n_steps: 64
    batch_size: 2048
    n_epochs: 5
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    # A memoryless pilot trades wind against noise: stiff enough to hold 0.1 m in a 1 m/s^2 wind,
    # its reaction to sensor noise breaks the 0.2 m/s hold. The error integral in the observation
    # (integral action, as a PID has), the last two commands and a charge for thrust changes pass
    # the robustness bar (docs/hover.md). The integral sums only within 0.3 m of the setpoint (no
    # wind-up on the way there; summing within 1 m throughout, the bar's wind stayed at 75-79 % to
    # 65 M env-steps). Under randomisation from the start that took 7-33 M env-steps to 95 % nominal
    # and one seed in eight never got there (on the ideal vehicle too: 0 % at 5 M). So the hover is
    # learnt first on the ideal vehicle with the integral summing within 1 m, at lr 1e-3 (95 % at
    # 2 M), then under randomisation with the 0.3 m integral at 3e-4. On the ideal vehicle thrust
    # changes are not charged: there the charge falls mostly on the exploration's own noise and
    # shrank it before seed 5 had found the setpoint (37.75 M to 95 %; without it 1.5 M). A pilot
    # learnt without the charge is too stiff for `realistic` (0 % from 0.5 M after the switch, with
    # the full charge or a quarter of it), so `mild` comes first, with the charge (docs/notebook/results.md).
    realism: realistic
    policy_kwargs: {log_std_init: -1.0, net_arch: [128, 128]}
    env_kwargs: {action_history: 2, error_integral: true, reward_weights: {in_tolerance: 5.0, thrust_change: -1.0}}
    curriculum:
      - {until: 4_000_000, realism: none, learning_rate: 1.0e-3,
         env_kwargs: {error_integral_radius_m: 1.0, reward_weights: {in_tolerance: 5.0}}}
      - {until: 8_000_000, realism: mild}
    eval_freq: 250_000
    eval_episodes: 100
    checkpoint_freq: 500_000

  ctbr:
    # The hover flown as a flight controller flies it: collective thrust and body rates at 50 Hz
    # into the on-board rate loop (docs/conventions.md), which closes the attitude on the true
    # body rates, so that sensor noise reaches only the pilot's position and attitude terms. For
    # the real airframes (docs/vehicles.md), whose motor pairs roll them 5-10 times faster than
    # the report's vehicle, where per-motor pilots answered the noise (docs/notebook/vehicles.md).
    # Otherwise the default's approach: the ideal vehicle first, then `mild`, then `realistic`
    # with the charge on thrust changes. That charge is in newtons: scale it by the report
    # vehicle's hover thrust over the airframe's (1.226 N per motor; `--hp` as the cards show).
    n_timesteps: 16_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 3.0e-4
    n_steps: 128
    batch_size: 8192
    n_epochs: 5
    gamma: 0.996
    gae_lambda: 0.98
    ent_coef: 0.0
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    realism: realistic
    policy_kwargs: {log_std_init: -2.0, net_arch: [128, 128]}
    env_kwargs: {action_mode: ctbr, control_rate_hz: 50, action_history: 2, error_integral: true,
                 reward_weights: {in_tolerance: 5.0, thrust_change: -1.0}}
    curriculum:
      - {until: 4_000_000, realism: none, learning_rate: 1.0e-3,
         env_kwargs: {error_integral_radius_m: 1.0, reward_weights: {in_tolerance: 5.0}}}
      - {until: 8_000_000, realism: mild}
    eval_freq: 500_000
    eval_episodes: 100
    checkpoint_freq: 500_000

  # One pilot for every airframe (docs/vehicles.md): each drone draws an airframe from 25 g to
  # 1.5 kg and thrust-to-weight 1.7 to 6 at every reset (vehicle: any), and flies it by normalised
  # motor commands through that airframe's thrust curve, at RAPTOR's 100 Hz. It has no vehicle
  # parameters to read: it infers them from the last 16 commands and the 4 observations before
  # this one (action and observation histories), as RAPTOR infers them in its recurrent state.
  # thrust_change is in newtons, so it is not charged: a newton is 1/50 of a big drone's thrust
  # and 8 times a Crazyflie's.
  generalist: &generalist
    n_timesteps: 40_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 3.0e-4
    n_steps: 64
    batch_size: 4096
    n_epochs: 5
    gamma: 0.995
    gae_lambda: 0.95
    ent_coef: 0.0
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    realism: realistic
    policy_kwargs: {log_std_init: -1.0, net_arch: [256, 256]}
    env_kwargs: {vehicle: any, action_mode: command, control_rate_hz: 100, action_history: 16,
                 observation_history: 4, error_integral: true, reward_weights: {in_tolerance: 5.0}}
    curriculum:
      - {until: 6_000_000, realism: none, learning_rate: 1.0e-3, env_kwargs: {error_integral_radius_m: 1.0}}
      - {until: 12_000_000, realism: mild}
    eval_freq: 500_000
    eval_episodes: 100
    checkpoint_freq: 1_000_000

  # The generalist that ships (any-vehicle): the generalist's policy and observations, cloned
  # from the privileged airframe-hover teacher (agilequad.training.teachers: it reads each
  # drone's airframe) with DAgger and no PPO after it (n_timesteps 0). Eight pretrain stages, each
  # with its own demonstrations: a looser teacher first (softer attitude loop, higher rate and
  # tilt limits: easier to imitate), then its defaults, the last three at a third, a tenth and
  # a thirtieth of the cloning's learning rate (86 -> 95 -> 96 -> 96 % on drawn airframes, the
  # camera 60 -> 66 -> 73 %); 31.5M env-steps, ideal physics
  # (docs/vehicles.md; PPO from the generalist's profile reached 77 % and PPO after the clone
  # lost what the clone had: docs/notebook/vehicles.md).
  generalist-student:
    <<: *generalist
    n_timesteps: 0
    realism: none
    curriculum: []
    pretrain:
      - {teacher: airframe-hover, steps: 500_000, action_noise: 0.02, epochs: 10, dagger_rounds: 4,
         dagger_epochs: 6, teacher_kwargs: {attitude: 0.5, wmax: 25, tilt_rad: 1.0}}
      - {teacher: airframe-hover, steps: 500_000, action_noise: 0.02, epochs: 4, dagger_rounds: 5,
         dagger_epochs: 4, teacher_kwargs: {attitude: 0.8, wmax: 25, tilt_rad: 1.0}}
      - {teacher: airframe-hover, steps: 500_000, action_noise: 0.02, epochs: 2, dagger_rounds: 5, dagger_epochs: 3}
      - {teacher: airframe-hover, steps: 500_000, action_noise: 0.02, epochs: 2, dagger_rounds: 5, dagger_epochs: 3}
      - {teacher: airframe-hover, steps: 1_000_000, action_noise: 0.02, epochs: 2, dagger_rounds: 4, dagger_epochs: 3}
      - {teacher: airframe-hover, steps: 1_000_000, action_noise: 0.02, epochs: 2, dagger_rounds: 4, dagger_epochs: 3,
         learning_rate: 3.0e-4}
      - {teacher: airframe-hover, steps: 1_000_000, action_noise: 0.02, epochs: 2, dagger_rounds: 4, dagger_epochs: 3,
         learning_rate: 1.0e-4}
      - {teacher: airframe-hover, steps: 1_000_000, action_noise: 0.02, epochs: 2, dagger_rounds: 4, dagger_epochs: 3,
         learning_rate: 3.0e-5}

  # The generalist-student's policy, cloned under `realistic` from the airframe-hover teacher with
  # its disturbance observer (observer_s 0.1 s: it meets the wind it estimates from the velocity's
  # change and the motors' thrust; drawn airframes under `realistic` 22 -> 73 %), and a memory of
  # 16 observations (160 ms, as its 16 actions) to estimate the same from. Five stages at the
  # teacher's defaults (its loose settings fail under `realistic`): 13M env-steps. 500k steps a
  # round: when a stage kept its samples raw and normalised, 1M over 5 rounds (19 GB with the rest)
  # did not fit in 24 GiB. A stage now keeps them once, raw (387 x 4 bytes each; 3.7 GiB at 500k).
  generalist-realistic:
    <<: *generalist
    n_timesteps: 0
    curriculum: []
    env_kwargs: {vehicle: any, action_mode: command, control_rate_hz: 100, action_history: 16,
                 observation_history: 16, error_integral: true, reward_weights: {in_tolerance: 5.0}}
    pretrain:
      - {teacher: airframe-hover, steps: 500_000, action_noise: 0.02, epochs: 10, dagger_rounds: 4,
         dagger_epochs: 6, teacher_kwargs: {observer_s: 0.1}}
      - {teacher: airframe-hover, steps: 500_000, action_noise: 0.02, epochs: 2, dagger_rounds: 5, dagger_epochs: 3,
         teacher_kwargs: {observer_s: 0.1}}
      - {teacher: airframe-hover, steps: 500_000, action_noise: 0.02, epochs: 2, dagger_rounds: 4, dagger_epochs: 3,
         teacher_kwargs: {observer_s: 0.1}}
      - {teacher: airframe-hover, steps: 500_000, action_noise: 0.02, epochs: 2, dagger_rounds: 4, dagger_epochs: 3,
         learning_rate: 3.0e-4, teacher_kwargs: {observer_s: 0.1}}
      - {teacher: airframe-hover, steps: 500_000, action_noise: 0.02, epochs: 2, dagger_rounds: 4, dagger_epochs: 3,
         learning_rate: 1.0e-4, teacher_kwargs: {observer_s: 0.1}}

agilequad/Track-v0:
  default:
    # Speeds of 0.5-2 m/s on figure-eights, Lissajous curves and random polynomials; the hover's
    # approach (the ideal vehicle first at lr 1e-3 with thrust changes not charged, then `mild`,
    # then `realistic` with the charge), with the last two commands in the observation. From `mild`
    # on the error costs 5 per metre and tolerance pays 2 (with the defaults' 2 and 1 it plateaued
    # at 80-82 % nominal, with these at 84 %; docs/notebook/track.md).
    n_timesteps: 24_000_000
    n_envs: 256
    policy: agilequad.training.policy:BoundedMeanPolicy
    learning_rate: 3.0e-4
    n_steps: 64
    batch_size: 2048
    n_epochs: 5
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    clip_range: 0.2
    max_grad_norm: 0.5
    normalize: true
    reward_variant: default
    realism: realistic
    policy_kwargs: {log_std_init: -1.0, net_arch: [128, 128]}
    env_kwargs: {action_history: 2, speed_mps: 1.25, speed_spread_mps: 0.75,
                 reward_weights: {thrust_change: -0.2, position_error: -5.0, in_tolerance: 2.0}}
    curriculum:
      - {until: 4_000_000, realism: none, learning_rate: 1.0e-3, env_kwargs: {reward_weights: {thrust_change: 0.0}}}
      - {until: 8_000_000, realism: mild}
    eval_freq: 250_000
    eval_episodes: 100
    checkpoint_freq: 500_000
