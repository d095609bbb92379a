# G-PAYN comparison for 004_sugar_box with the superquadric grasp generator.
# `paper`: the paper's settings (vision observations, 2x1024 nets, 5M steps, 1M demo transitions, GPU).
# `cpu`: a reduced setting that finishes within 90 minutes on 2 CPU cores (state observations, 2x256 nets, fewer
# steps and demos); every plot and card made with it says so.
object: 004_sugar_box
generator: superquadric
methods: [gpayn, sac, oerld, awac, rlpd, ibrl]  # rlpd, ibrl: beyond the paper
seed: 0
budgets:
  paper:
    demo_episodes: 1650          # ~1M transitions at ~610 steps per demo, as the reference's demo buffer
    workers: 8
    train:
      obs: vision
      steps: 5000000
      eval_every: 100000
      eval_episodes: 5
      device: cuda
      max_episode_steps: 2000
      sac: {hidden_sizes: [1024, 1024], batch_size: 256, buffer_size: 1000000}
      methods: {awac: {offline_steps: 25000}}
  cpu:
    demo_episodes: 40
    workers: 2
    parallel_methods: 2
    train:
      obs: state
      steps: 100000
      eval_every: 10000
      eval_episodes: 20
      device: cpu
      max_episode_steps: 1000
      # initial_alpha / target_entropy: the paper's 1.0 / -15 assume 5e5 updates; this budget makes 1e4, where alpha
      # would still be ~0.2 at the end and the policy near uniform (docs/learning.md, section 1)
      # n_step: 3-step returns (the paper: 1-step): on the sugar box with the Markov state they lift G-PAYN's last-3
      # success from 0.51 to 0.67 over 3 seeds and cut moved objects from 0.18 to 0.02 (docs/learning.md, section 18)
      sac: {hidden_sizes: [256, 256], batch_size: 256, buffer_size: 200000, matmul_precision: auto,
            initial_alpha: 0.01, target_entropy: -7.5, n_step: 3}
      # rlpd, ibrl: 2 critic steps and 1 actor step per 10 env steps (published: 20 + 1 per env step for rlpd,
      # 2.5 + 0.5 for ibrl): what 2 cores afford with 10 (rlpd) or 5 (ibrl) critics, 1-1.4x the learner time of
      # the former 2-critic rlpd at 1 update per 2 steps; ibrl's BC: 20k updates of a 3 x 256 net (published 100k,
      # 3 x 1024)
      methods: {awac: {offline_steps: 5000},
                rlpd: {train_freq: 10, gradient_steps: 2, actor_update_interval: 2},
                ibrl: {train_freq: 10, gradient_steps: 2, actor_update_interval: 2, bc_updates: 20000,
                       bc_hidden_sizes: [256, 256, 256]}}
