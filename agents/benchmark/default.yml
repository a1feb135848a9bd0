# The default benchmark: learned (PPO, SAC; 5 training seeds) against the analytic
# controllers on the task distributions of the newest ids, evaluated on held-out episodes
# (seeds 7000-7049) and, for tracking, on references of other families than the one trained
# on. The results on DiskTrack-v1 (random_turns) are kept in benchmarks/results/disktrack-v1.
#   nonholo benchmark run agents/benchmark/default.yml --out benchmarks/results/default
#   nonholo benchmark report benchmarks/results/default
# A rerun of the first command continues an interrupted benchmark.
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7000
cpus_per_trial: 1
tasks:
  - name: track
    env: nonholo/DiskTrack-v2       # a new "moderate_turns" reference each episode
    action_modes: [torque, nu]
    controllers: [lean, thesis]
    evaluate:
      - name: moderate_turns        # the training family, on the held-out episode seeds
      - name: random_turns          # v1's wider family: its fast, sharp corner included
        env_kwargs: {reference: random_turns}
      - name: circle                # other references, never trained on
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
      - name: circle_case5          # the circle under cases 5 / 6, where lean succeeds in
        env_kwargs: {reference: circle}   # about 50% / 80% (its offset sits on the bar)
        scenario: table5.1-case5
      - name: circle_case6
        env_kwargs: {reference: circle}
        scenario: table5.1-case6
  - name: p2p
    env: nonholo/DiskPointToPoint-v1   # target and horizon drawn per episode
    action_modes: [torque, nu]
    controllers: [lean, thesis]
  - name: crane
    env: nonholo/CraneTransport-v1     # goal, start swing and load drawn per episode
    action_modes: [torque, delta]
    controllers: [thesis, plan-lqr]
algorithms:
  - name: ppo                       # agents/hyperparams/ppo.yml
    timesteps: {track: 12000000, p2p: 2000000, crane: 1000000}
    eval_freq: 500000               # learning curves; the default 20k costs a third of a run
    checkpoint_freq: 500000         # resumable; fewer files than the default 50k
  - name: ppo                       # the clone of lean alone (no RL steps): bc-lean
    tasks: [track]                  # 6 DAgger rounds (2 before): seed 0's students succeeded
    timesteps: 0                    # in 0%, 68%, 85%, 92%, 92% and 90% of the rounds'
    # episodes; the clone alone 88% on tuning episodes 9000-9049 and 100% on the figure-eight
    # (PPO from the 2-round clones: 0-26% there). The benchmark's clones, built the same way,
    # differ: 2%, 4%, 56%, 0% and 100% on the held-out figure-eight (docs/benchmark.md)
    pretrain: &track_clone {teacher: lean, episodes: 40, dagger: 6, noise: 0.1, value_episodes: 20}
  - name: ppo                       # PPO started from that clone
    tasks: [track]
    timesteps: {track: 3000000}
    pretrain: *track_clone
    # small steps from a good policy: on seed 0's clone, 400k steps at lr 3e-4 clipped 18-27%
    # of the samples per update (approx. KL 0.02-0.03), lr 1e-4 with target_kl 0.02 3-9%
    # (KL 0.01); both kept the clone's return, and its value fit explained 76% of the
    # first rollout's returns
    hyperparams: {learning_rate: 0.0001, target_kl: 0.02}
    eval_freq: 500000
    checkpoint_freq: 500000
  - name: ppo                       # the clone of lean alone (no RL steps): bc-lean
    tasks: [p2p]                    # 10 DAgger rounds: seed 0's students succeeded in 18% of
    timesteps: 0                    # round 1's episodes, 85% of round 6's, 95% of round 10's
    pretrain: &p2p_clone {teacher: lean, episodes: 40, dagger: 10, noise: 0.1, value_episodes: 20}
  - name: ppo                       # PPO from that clone (the same clone, trained once)
    tasks: [p2p]
    timesteps: {p2p: 1000000}
    pretrain: *p2p_clone
    # about 4 episodes per update (n_steps 256) at lr 1e-4 lost a clone's success (84% ->
    # 20% in 600k steps); 8 times the rollout at half the rate raised it (84% -> 92%; the
    # 10-round clone 94% -> 96%; seed 0, tuning episodes 9000-9049)
    hyperparams: {learning_rate: 0.00005, target_kl: 0.01, n_steps: 2048, batch_size: 1024}
    eval_freq: 500000
    checkpoint_freq: 500000
  - name: ppo                       # the same from a clone of lean planning at every step
    tasks: [p2p]                    # (lean-replan: its actions follow from the observation;
    timesteps: {p2p: 1000000}       # lean's clone fitted 2.5x worse on seed 0)
    pretrain: {teacher: lean-replan, episodes: 40, dagger: 2, noise: 0.1, value_episodes: 20}
    hyperparams: {learning_rate: 0.0001, target_kl: 0.02}
    eval_freq: 500000
    checkpoint_freq: 500000
  - name: ppo                       # the clone of plan-lqr alone (no RL steps): bc-plan-lqr
    tasks: [crane]                  # on tuning episodes 9000-9049 seed 0's clone succeeded
    action_modes: [delta]           # in 6 of 50 (plan-lqr 48); DAgger rounds and PPO from
    timesteps: 0                    # it lost that (docs/training.md); of the crane's modes
    # plan-lqr acts in delta only (its LQR: delta and v)
    pretrain: {teacher: plan-lqr, episodes: 40, noise: 0.05, epochs: 300, net_arch: [256, 256],
               lr_schedule: cosine, value_episodes: 0}
  - name: sac                       # agents/hyperparams/sac.yml
    timesteps: {track: 500000, p2p: 300000, crane: 200000}
    # 16 batched envs, one gradient step per 8 env steps: sac.yml's single env with one per
    # step ran ~60 steps/s beside another cell (2.5 h per track cell)
    hyperparams: {n_envs: 16, train_freq: 1, gradient_steps: 2}
