# The paper's future work (its limitations section): exploration schemes and noise types, compared
# on the task where the paper's recipe only pushes. DextGen/BarrettSphere-v2 with the paper's plain
# recipe rolls the sphere to goals on the table and never lifts it (high goals 0.00 at 4.8M,
# docs/results/paper.md); each arm adds one exploration aid (docs/usage.md), the same budget for all.
# metrics.csv and summary.csv carry the high-goal success and the lift rate: the grasp itself.
#
# The demonstrations: 100 episodes of the env's scripted grasp (all successful), recorded with
#   dextgen demos --env DextGen/BarrettSphere-v2 --episodes 100 --seed 100000 --out experiments/demos/barrett_sphere_100.npz
# (seeds apart from the training and test episodes').
name: exploration
title: "Exploration aids on DextGen/BarrettSphere-v2"
claim: "the plain recipe pushes; an exploration aid makes the hand lift (high-goal success > 0)"
arms:
  - name: plain
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
  - name: grasped_start
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {train_env_kwargs: {start_grasped: 0.5}}
  - name: demos_bc
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {demos: experiments/demos/barrett_sphere_100.npz, precision: fp32}
  - name: energy
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {replay_priority: energy}
  - name: ou_noise
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {noise_type: ou}
  - name: uniform_noise
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {noise_type: uniform}
  - name: parameter_noise
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {noise_type: parameter}
  - name: grasped_start_demos_bc
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/barrett_sphere_100.npz, precision: fp32}
  # the pair, its hand left out of the exploration (head_noise): the trainer's noise makes a held
  # grasp let go (docs/results/grasp_noise_probe/); bf16 where the CPU has it (the BC loss has it too)
  - name: grasped_start_demos_bc_hand_still
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/barrett_sphere_100.npz, head_noise: {hand: 0.0}}
  # and gentler noise on the palm (Gaussian 0.1, random actions 0.1 of the steps): with it the
  # scripted carry keeps every high-goal grasp (0.82 success) where the trainer's 0.2 / 0.3 keeps
  # 44 % of them (docs/results/grasp_noise_probe/)
  - name: grasped_start_demos_bc_gentle
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/barrett_sphere_100.npz, head_noise: {hand: 0.0}, noise_eps: 0.1, random_eps: 0.1}
  # the same, its learning rates held for the first half of the epochs, then cosine down to 0.1x:
  # the gentle arm's test success swings by 0.2 between neighbouring epochs late in its runs
  - name: grasped_start_demos_bc_gentle_cosine
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/barrett_sphere_100.npz, head_noise: {hand: 0.0}, noise_eps: 0.1, random_eps: 0.1, lr_schedule: cosine, lr_decay_start: 0.5, lr_final: 0.1}
scales:
  reduced:
    workers: 2
    seeds: [0]
    budget: 800000
    # the paper's cube config with batch 512 a worker: 2.9x its env steps/s on a CPU without native
    # bf16 (docs/results/time_to_grasp/), so that 2.4M env steps fit a session here
    set: {batch_size: 512}
    # the best pair goes on to the issue's 2.4M target (its curve to 800k compares with the rest)
    budgets: {grasped_start_demos_bc: 2400000}
