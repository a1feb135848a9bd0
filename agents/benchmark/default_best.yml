# default.yml's plain PPO and SAC runs on DiskTrack-v2, each evaluated by its best model
# instead of its final one (issue 18): the best by the run's own evaluations during
# training (envs seeded from seed + 10000), as rl-zoo3's --load-best picks it; no run is
# trained again.  The choice of the best model was made on DiskPointToPoint's tuning
# episodes (guided_best.yml), not on these.  Run (default's track cells copied in first, so
# that only the evaluations run):
#   nonholo benchmark run agents/benchmark/default_best.yml --out benchmarks/results/default-best
#   nonholo benchmark report benchmarks/results/default-best
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7000
cpus_per_trial: 1
tasks:
  - name: track                     # default.yml's task, unchanged
    env: nonholo/DiskTrack-v2
    action_modes: [torque, nu]
    controllers: [lean, thesis]
    evaluate:
      - name: moderate_turns
      - name: random_turns
        env_kwargs: {reference: random_turns}
      - name: circle
        env_kwargs: {reference: circle}
      - name: line
        env_kwargs: {reference: line}
      - name: figure8
        env_kwargs: {reference: figure8}
      - name: random
        env_kwargs: {reference: random}
      - name: case5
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
algorithms:
  - name: ppo                       # default.yml's plain PPO, evaluated by its best model
    timesteps: 12000000
    eval_freq: 500000
    checkpoint_freq: 500000
    model: best
  - name: sac                       # default.yml's plain SAC, evaluated by its best model
    timesteps: 500000
    hyperparams: {n_envs: 16, train_freq: 1, gradient_steps: 2}
    model: best
