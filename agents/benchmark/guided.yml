# Plain PPO on DiskPointToPoint-v1 with the Gramian guide (issue 18).  Without it plain PPO
# and SAC arrive in none of the held-out episodes (docs/benchmark.md): the per-step reward
# sums to at most 1 over an episode and the bonus at t_f pays only within about 1 m of P2,
# so PPO learns to stay up.  guide="gramian" plans chapter 4's path (4.10)-(4.17) at each
# reset, puts the contact point's errors against it in the observation (entries 20-31) and
# pays DiskTrack's reward for tracking it; success is unchanged (within 0.2 m and 0.3 m/s
# of P2's position and velocity at t_f).  No controller acts: the network is plain.  The
# recipe is ppo.yml's DiskTrack-v2 entry (64 batched envs, lin_1e-3, gamma 0.99, the rotor
# penalty, the default tracking_scale 0.5 m), 6M steps instead of 12M (sharp.yml's 4M steps
# with tracking_scale 0.15 m left DiskTrack-v2 at 1-2 of 50).  Evaluated on held-out
# episodes 7100-7149 beside lean on the same episodes.  Run:
#   nonholo benchmark run agents/benchmark/guided.yml --out benchmarks/results/guided
#   nonholo benchmark report benchmarks/results/guided
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7100
cpus_per_trial: 1
tasks:
  - name: p2p_guided
    env: nonholo/DiskPointToPoint-v1
    env_kwargs: {guide: gramian, max_tracking_error: 5.0}
    action_modes: [torque, nu]        # torque's cells run first
    controllers: [lean]
    evaluate: &eval_sets
      - name: nominal
      - name: case5                 # Table 5.1 case 5 plant, nominal policies
        scenario: table5.1-case5
      - name: disturbed
        scenario: disturbed
  # the 6M-step cells took 5 minutes a seed and missed by little (final errors 0.2-0.33 m
  # against the 0.2 m bar): twice the steps, and the sharper tracking term that pays for
  # closing 0.2 m to 0.1 m 4.5 times as much as the default (0.17 against 0.037 a step)
  - name: p2p_guided_sharp
    env: nonholo/DiskPointToPoint-v1
    env_kwargs: {guide: gramian, max_tracking_error: 5.0, tracking_scale: 0.15}
    action_modes: [torque, nu]
    controllers: [lean]
    evaluate: *eval_sets
algorithms:
  - name: ppo                       # DiskTrack-v2's recipe of agents/hyperparams/ppo.yml
    timesteps: {p2p_guided: 6000000, p2p_guided_sharp: 12000000}
    hyperparams: {n_envs: 64, n_steps: 128, batch_size: 2048, gamma: 0.99, n_epochs: 5,
                  learning_rate: lin_1e-3,
                  env_kwargs: {max_tracking_error: 5.0, rotor_penalty: [0.3, 0.5]}}
    eval_freq: 500000
    checkpoint_freq: 500000
  # plain SAC on the default-scale guided task: agents/hyperparams/sac.yml's DiskTrack-v2
  # recipe (gamma 0.98: the guided reward is DiskTrack's tracking reward), in the default
  # spec's SAC set-up (16 batched envs, 2 gradient steps a vector step) and its point-to-point
  # budget of 300k steps (20 min a seed beside another).  Torque mode only: its five seeds
  # arrived in none of the held-out episodes (returns still rising, 290-400 against lean's
  # 512), and the nu cells would have held both cores for another 50 minutes
  - name: sac
    tasks: [p2p_guided]
    action_modes: [torque]
    timesteps: 300000
    hyperparams: {n_envs: 16, train_freq: 1, gradient_steps: 2, gamma: 0.98}
