# Beyond `lean` (issue 18): plain SAC trained on the circle with the disk radius randomised
# by +-12% (Table 5.1 cases 5 and 6 are a = 0.36 and 0.44 m; the layer and the controllers
# keep a = 0.4 m), evaluated without the randomisation on the circle, under cases 5 and 6
# and under `disturbed`, and on references it was not trained on (`moderate_turns`, nominal
# and case 5), on the held-out episodes 7000-7049.  Run:
#   nonholo benchmark run agents/benchmark/randomised.yml --out benchmarks/results/randomised
# A probe of training seed 0 (tuning episodes 9000-9049) succeeded in 50 of 50 under case 5
# (`lean` 16) and 49 of 50 under case 6 (`lean` 47): docs/training.md.
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7000
cpus_per_trial: 1
tasks:
  - name: circle_rand
    env: nonholo/DiskTrack-v2
    env_kwargs: {reference: circle, randomize: {a: 0.12}}
    action_modes: [torque]
    controllers: [lean]
    evaluate:                       # randomize: null: the plant of the scenario only
      - {name: circle, env_kwargs: {randomize: null}}
      - {name: circle_case5, env_kwargs: {randomize: null}, scenario: table5.1-case5}
      - {name: circle_case6, env_kwargs: {randomize: null}, scenario: table5.1-case6}
      - {name: circle_disturbed, env_kwargs: {randomize: null}, scenario: disturbed}
      # references it was not trained on: DiskTrack-v2's own family, nominal and case 5
      - {name: moderate_turns, env_kwargs: {randomize: null, reference: moderate_turns}}
      - name: moderate_case5
        env_kwargs: {randomize: null, reference: moderate_turns}
        scenario: table5.1-case5
algorithms:
  - name: sac                       # agents/hyperparams/sac.yml, as the default spec runs it
    timesteps: 500000
    hyperparams: {n_envs: 16, train_freq: 1, gradient_steps: 2}
