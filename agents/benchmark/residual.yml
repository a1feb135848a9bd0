# Beyond `lean` under `disturbed` (issue 18): residual PPO on `lean` (the action is
# clip(lean + 0.3 * agent), agents.residual.ResidualAction), trained on DiskTrack-v2's
# moderate_turns with the `disturbed` scenario's random torques (standard deviations 2, 0.5,
# 0.5 N m on psi1, alpha1, alpha2, redrawn every step), with the default reward and with a
# sharper tracking term (tracking_scale 0.05 m instead of 0.5: lean's tracking error is
# 0.02-0.04 m, where the default term is flat).  Evaluated with the default reward on the
# held-out episodes 7000-7049 under `disturbed` and without it, and on the circle (a
# reference it was not trained on), beside `lean` on the same episodes.  Run:
#   nonholo benchmark run agents/benchmark/residual.yml --out benchmarks/results/residual
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7000
cpus_per_trial: 1
tasks:
  - name: track_disturbed_sharp
    env: nonholo/DiskTrack-v2
    env_kwargs: {torque_disturbance: [2.0, 0.5, 0.5], tracking_scale: 0.05}
    action_modes: [torque]
    controllers: [lean]
    evaluate: &eval_sets            # an eval set's env_kwargs win over its scenario's
      - {name: disturbed, env_kwargs: {tracking_scale: 0.5}, scenario: disturbed}
      - {name: nominal, env_kwargs: {torque_disturbance: null, tracking_scale: 0.5}}
      - name: circle_disturbed
        env_kwargs: {reference: circle, tracking_scale: 0.5}
        scenario: disturbed
      - name: circle
        env_kwargs: {torque_disturbance: null, reference: circle, tracking_scale: 0.5}
  - name: track_disturbed
    env: nonholo/DiskTrack-v2
    env_kwargs: {torque_disturbance: [2.0, 0.5, 0.5]}
    action_modes: [torque]
    controllers: [lean]
    evaluate: *eval_sets
algorithms:
  - name: ppo                       # agents/hyperparams/ppo.yml's DiskTrack-v2 recipe
    residual: lean
    timesteps: 1000000
    eval_freq: 250000
    checkpoint_freq: 250000
