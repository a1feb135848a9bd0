# The default benchmark: learned (PPO, SAC; 5 training seeds) against the analytic
# controllers, on held-out episodes (seeds 7000-7049) and, for tracking, held-out references.
#   nonholo benchmark run agents/benchmark/default.yml --out benchmarks/results/default
#   nonholo benchmark report benchmarks/results/default
# A rerun of the first command continues an interrupted benchmark.
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7000
cpus_per_trial: 1
tasks:
  - name: track
    env: nonholo/DiskTrack-v0
    env_kwargs: {reference: random}
    action_modes: [torque, nu]
    controllers: [lean, thesis]
    evaluate:
      - name: random          # random smooth references of the held-out episode seeds
      - name: circle
        env_kwargs: {reference: circle}
      - name: line
        env_kwargs: {reference: line}
      - name: figure8
        env_kwargs: {reference: figure8}
      - name: case5           # Table 5.1 case 5 plant, nominal policies
        scenario: table5.1-case5
      - name: case6
        scenario: table5.1-case6
      - name: disturbed
        scenario: disturbed
  - name: p2p
    env: nonholo/DiskPointToPoint-v0
    action_modes: [torque, nu]
    controllers: [lean, thesis]
  - name: crane
    env: nonholo/CraneTransport-v0
    action_modes: [torque, delta]
    controllers: [thesis, plan-lqr]
algorithms:
  - name: ppo
    timesteps: 12000000       # ~15 minutes of PPO on 2 cores (agents/hyperparams/ppo.yml)
  - name: sac
    timesteps: 500000         # ~15 minutes of SAC (about 600 env steps/s)
