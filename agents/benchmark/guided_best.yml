# guided.yml's PPO runs, each evaluated by its best model instead of its final one (issue
# 18): the best by the run's own evaluations during training (every 500k steps, 5 episodes
# on envs seeded from seed + 10000), as rl-zoo3's --load-best picks it; no run is trained
# again.  Chosen on tuning episodes 9000-9049, never the held-out ones: there the final
# models of p2p_guided_sharp's torque seeds 0-4 succeeded in 96, 100, 90, 76, 100% of the
# episodes and their best models in 100, 100, 94, 94, 100%.  Run (the guided cells copied
# in first, so that only the evaluations run):
#   nonholo benchmark run agents/benchmark/guided_best.yml --out benchmarks/results/guided-best
#   nonholo benchmark report benchmarks/results/guided-best
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7100
cpus_per_trial: 1
tasks:
  - name: p2p_guided
    env: nonholo/DiskPointToPoint-v1
    env_kwargs: {guide: gramian, max_tracking_error: 5.0}
    action_modes: [torque, nu]
    controllers: [lean]
    evaluate: &eval_sets
      - name: nominal
      - name: case5
        scenario: table5.1-case5
      - name: disturbed
        scenario: disturbed
  - name: p2p_guided_sharp
    env: nonholo/DiskPointToPoint-v1
    env_kwargs: {guide: gramian, max_tracking_error: 5.0, tracking_scale: 0.15}
    action_modes: [torque, nu]
    controllers: [lean]
    evaluate: *eval_sets
algorithms:
  - name: ppo                       # guided.yml's entry, evaluated by its best model
    timesteps: {p2p_guided: 6000000, p2p_guided_sharp: 12000000}
    hyperparams: {n_envs: 64, n_steps: 128, batch_size: 2048, gamma: 0.99, n_epochs: 5,
                  learning_rate: lin_1e-3,
                  env_kwargs: {max_tracking_error: 5.0, rotor_penalty: [0.3, 0.5]}}
    eval_freq: 500000
    checkpoint_freq: 500000
    model: best
