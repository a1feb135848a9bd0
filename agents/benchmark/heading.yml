# Plain PPO on DiskTrack-v2 observing in the disk's heading frame (issue 18).  The default
# benchmark's plain PPO (12M steps) reached IQM 0.86 (torque) and 0.84 (nu) on moderate_turns,
# with a median tracking error of 0.09-0.2 m against lean's 0.024 m.  Its observation gives
# the tracking errors and the reference's derivatives in the ground frame, so the network must
# learn to rotate them by the heading phi, a product of inputs that a 64x64 tanh network fits
# poorly; lean reads them in the reference's own frame.  With observation_frame="heading" the
# planar entries arrive rotated by -phi (the plant is the same under a rotation of the ground
# plane).  Chosen on tuning episodes 9000-9049 (torque, seed 0, outside the benchmark); the
# recipe is ppo.yml's DiskTrack-v2 entry unchanged.  Evaluated on held-out episodes
# 7200-7249, a block no cell has been evaluated or tuned on, beside lean on the same episodes.
# The task p2p_heading does the same for guided_best.yml's p2p_guided_sharp in nu mode.
# Added after those cells (December 25, 2026), on the same held-out block and not tuned on it:
# plain SAC on track_heading in torque mode at half the default spec's 500k steps (the ground
# frame's 500k ran 24-31 min a seed beside another cell, over issue 18's 15 min), and the
# task track_heading_rand: the tracking task with the disk radius drawn within +-12% each
# episode (randomised.yml's range, Table 5.1 cases 5 and 6 inside it), plain PPO in torque
# mode, evaluated on the nominal plant, cases 5 and 6 and `disturbed`.
#   nonholo benchmark run agents/benchmark/heading.yml --out benchmarks/results/heading
#   nonholo benchmark report benchmarks/results/heading
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7200
cpus_per_trial: 1
tasks:
  - name: track_heading
    env: nonholo/DiskTrack-v2
    env_kwargs: {observation_frame: heading}
    action_modes: [torque, nu]
    controllers: [lean]
    evaluate:
      - name: moderate_turns        # the training family
      - name: random_turns          # v1's wider family
        env_kwargs: {reference: random_turns}
      - name: circle                # references never trained on
        env_kwargs: {reference: circle}
      - name: line
        env_kwargs: {reference: line}
      - name: figure8
        env_kwargs: {reference: figure8}
      - name: random
        env_kwargs: {reference: random}
      - name: case5                 # Table 5.1 case 5 plant, nominal policies
        scenario: table5.1-case5
      - name: case6
        scenario: table5.1-case6
      - name: disturbed
        scenario: disturbed
      - name: circle_case5
        env_kwargs: {reference: circle}
        scenario: table5.1-case5
      - name: circle_case6
        env_kwargs: {reference: circle}
        scenario: table5.1-case6
  # DiskPointToPoint with the Gramian guide in nu mode, where guided_best.yml's seeds split
  # (IQM 0.56): the same task and recipe, observed in the heading frame; its cells run after
  # the tracking task's
  - name: p2p_heading
    env: nonholo/DiskPointToPoint-v1
    env_kwargs: {guide: gramian, max_tracking_error: 5.0, tracking_scale: 0.15,
                 observation_frame: heading}
    action_modes: [nu]
    controllers: [lean]
    evaluate:
      - name: nominal
      - name: case5
        scenario: table5.1-case5
      - name: disturbed
        scenario: disturbed
  # randomised.yml's +-12% disk radius on the tracking task in the heading frame; every
  # evaluation set without the randomisation (the plant of its scenario only)
  - name: track_heading_rand
    env: nonholo/DiskTrack-v2
    env_kwargs: {observation_frame: heading, randomize: {a: 0.12}}
    action_modes: [torque]
    controllers: [lean]
    evaluate:
      - {name: moderate_turns, env_kwargs: {randomize: null}}
      - {name: case5, env_kwargs: {randomize: null}, scenario: table5.1-case5}
      - {name: case6, env_kwargs: {randomize: null}, scenario: table5.1-case6}
      - {name: disturbed, env_kwargs: {randomize: null}, scenario: disturbed}
      - {name: circle, env_kwargs: {randomize: null, reference: circle}}
      - name: circle_case5
        env_kwargs: {randomize: null, reference: circle}
        scenario: table5.1-case5
      - name: circle_case6
        env_kwargs: {randomize: null, reference: circle}
        scenario: table5.1-case6
algorithms:
  - name: ppo                       # agents/hyperparams/ppo.yml's DiskTrack-v2 recipe
    tasks: [track_heading, track_heading_rand]
    timesteps: {track_heading: 12000000, track_heading_rand: 12000000}
    eval_freq: 500000
    checkpoint_freq: 500000
  - name: sac                       # default.yml's SAC at half its steps, torque mode
    tasks: [track_heading]
    action_modes: [torque]
    timesteps: {track_heading: 250000}
    hyperparams: {n_envs: 16, train_freq: 1, gradient_steps: 2}
  - name: ppo                       # guided_best.yml's entry, evaluated by its best model
    tasks: [p2p_heading]
    timesteps: {p2p_heading: 12000000}
    hyperparams: {n_envs: 64, n_steps: 128, batch_size: 2048, gamma: 0.99, n_epochs: 5,
                  learning_rate: lin_1e-3,
                  env_kwargs: {max_tracking_error: 5.0, rotor_penalty: [0.3, 0.5]}}
    eval_freq: 500000
    checkpoint_freq: 500000
    model: best
