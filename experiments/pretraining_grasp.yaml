# Paper claim 2 on grasps that lift: the BarrettHand pre-trained on the sphere against one from
# scratch, on the cylinder, every arm with the exploration aid that made the hand lift
# (docs/results/exploration.md: half of the training episodes start grasped, and 100 scripted
# demonstrations of the arm's own object with a BC loss behind a Q-filter). The plain recipe's
# arms (experiments/pretraining.yaml) start from a sphere policy that only pushes; here the
# pre-trained arm starts from one that lifts. The aid departs from the paper's recipe (it uses
# prior knowledge: the env's scripted grasp), the same in both cylinder arms.
#
# The demonstrations, seeds apart from the training and test episodes':
#   dextgen demos --env DextGen/BarrettSphere-v2 --episodes 100 --seed 100000 --out experiments/demos/barrett_sphere_100.npz
#   dextgen demos --env DextGen/BarrettCylinder-v2 --episodes 100 --seed 100000 --out experiments/demos/barrett_cylinder_100.npz
name: pretraining_grasp
title: "Pre-training with grasps that lift: DextGen/BarrettSphere-v2 to DextGen/BarrettCylinder-v2 (grasped starts + demonstrations)"
claim: "pre-trained starts near 0.7 and reaches 0.95 in 160-277 paper epochs; scratch in 407-688"
arms:
  - name: sphere
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/barrett_sphere_100.npz, precision: fp32}
  - name: pretrained
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettCylinder-v2
    init_from: sphere
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/barrett_cylinder_100.npz, precision: fp32}
  - name: scratch
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettCylinder-v2
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/barrett_cylinder_100.npz, precision: fp32}
scales:
  reduced:
    workers: 2
    seeds: [0]
    budget: 800000
    # the sphere to 1.2M: the pair's seed-0 run was at 0.62 there, lifting (exploration_reduced/)
    budgets: {sphere: 1200000}
    # batch 512 a worker, as experiments/exploration.yaml (docs/results/time_to_grasp/)
    set: {batch_size: 512}
  full:
    workers: 16
    hosts: 2
    seeds: [1, 50, 100, 150, 200]
    budget: 56000000    # 700 paper epochs (scratch needs up to 688)
    budgets: {sphere: 24000000, pretrained: 24000000}
    set: {rollouts_per_worker: 2, envs_per_worker: 2, batch_size: 256}
