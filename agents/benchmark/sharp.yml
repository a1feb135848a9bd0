# Plain PPO on DiskTrack-v2 with a sharper tracking term (issue 18).  The default benchmark's
# plain PPO (12M steps) reached IQM 0.86 (torque) and 0.84 (nu) on moderate_turns: its
# tracking error has a median of 0.09-0.2 m against lean's 0.024 m, and most of its misses
# end the episode upright at 0.26-0.5 m from the reference, just past the 0.25 m bar.  The
# default term (tracking_scale 0.5 m) pays little for the difference: 0.09 between 0.1 and
# 0.25 m.  With tracking_scale 0.15 m it pays 0.2 a step.  The recipe is ppo.yml's DiskTrack-v2
# entry, trained for 4M steps (the issue's 15-minute budget) instead of 12M.  Evaluated with
# the default reward on held-out episodes 7100-7149, a block no cell has been evaluated or
# tuned on, beside lean on the same episodes.  Run:
#   nonholo benchmark run agents/benchmark/sharp.yml --out benchmarks/results/sharp
#   nonholo benchmark report benchmarks/results/sharp
# Stopped after torque seeds 0 and 1 (December 25, 2026; a rerun continues it): 2 and 1 of
# 50 on moderate_turns, tracking errors of about 1 m (benchmarks/results/sharp).
seeds: [0, 1, 2, 3, 4]
episodes: 50
eval_seed: 7100
cpus_per_trial: 1
tasks:
  # the 4M-step cells learned to stay up, not to track: the same term with the default
  # recipe's 12M steps (8.8 minutes alone on the 2 cores), torque mode; its cells run first
  - name: track_sharp12
    env: nonholo/DiskTrack-v2
    env_kwargs: {tracking_scale: 0.15}
    action_modes: [torque]
    controllers: [lean]
    evaluate: &sharp_sets           # an eval set's env_kwargs win over the task's
      - name: moderate_turns        # the training family
        env_kwargs: {tracking_scale: 0.5}
      - name: random_turns          # v1's wider family
        env_kwargs: {reference: random_turns, tracking_scale: 0.5}
      - name: circle                # references never trained on
        env_kwargs: {reference: circle, tracking_scale: 0.5}
      - name: line
        env_kwargs: {reference: line, tracking_scale: 0.5}
      - name: figure8
        env_kwargs: {reference: figure8, tracking_scale: 0.5}
      - name: disturbed
        env_kwargs: {tracking_scale: 0.5}
        scenario: disturbed
  - name: track_sharp
    env: nonholo/DiskTrack-v2
    env_kwargs: {tracking_scale: 0.15}
    action_modes: [torque, nu]
    controllers: [lean]
    evaluate: *sharp_sets
algorithms:
  - name: ppo                       # agents/hyperparams/ppo.yml's DiskTrack-v2 recipe
    timesteps: {track_sharp12: 12000000, track_sharp: 4000000}
    eval_freq: 500000
    checkpoint_freq: 500000
