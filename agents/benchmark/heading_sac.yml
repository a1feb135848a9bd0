# Plain SAC on DiskTrack-v2 in the heading frame within issue 18's 15 minutes a seed.
# heading.yml's SAC (250k steps, train_freq 1, gradient_steps 2 on 16 batched envs: one
# gradient step per 8 env steps) trained in 10-11 min a seed but reached only IQM 0.80.
# Here: the default spec's 500k steps with one gradient step per 16 env steps (the same
# 31k gradient steps in all).  Chosen on tuning episodes 9000-9049 (torque, training seed 0,
# outside the benchmark): 46/50 at a median tracking RMSE of 0.078 m in 12.5 min, against
# 41/50 at 0.171 m for heading.yml's seed 0 (lean 48/50, 0.027 m).  Evaluated on held-out
# episodes 7300-7349, a block no cell has been evaluated or tuned on, beside lean on the
# same episodes.
#   nonholo benchmark run agents/benchmark/heading_sac.yml --out benchmarks/results/heading-sac
#   nonholo benchmark report benchmarks/results/heading-sac
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7300
cpus_per_trial: 1
tasks:
  - name: track_heading
    env: nonholo/DiskTrack-v2
    env_kwargs: {observation_frame: heading}
    action_modes: [torque]
    controllers: [lean]
    evaluate:
      - name: moderate_turns        # the training family
      - name: random_turns          # v1's wider family
        env_kwargs: {reference: random_turns}
      - name: circle                # references never trained on
        env_kwargs: {reference: circle}
      - name: figure8
        env_kwargs: {reference: figure8}
      - name: case5                 # Table 5.1 case 5 plant, nominal policies
        scenario: table5.1-case5
      - name: case6
        scenario: table5.1-case6
      - name: disturbed
        scenario: disturbed
algorithms:
  - name: sac                       # agents/hyperparams/sac.yml
    timesteps: 500000
    hyperparams: {n_envs: 16, train_freq: 1, gradient_steps: 1}
