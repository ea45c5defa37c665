# Paper claim 1: the 6D orientation head against Euler angles, on the parallel-jaw cube with an
# orientation goal and the curriculum (tolerance from pi, /1.25 each time success >= 0.75, down to
# 0.2 rad). The paper: the 6D head reaches 0.95 in 53-90 epochs (80k env steps each), Euler angles
# need 108-161.
# The cube starts within +-0.05 rad of its rest yaw, as in the authors' orientation envs
# (envs/parallel_jaw/flat_orient*.py); with any start yaw (the env's default) the position stage
# learned about 4x more slowly than the position-only cube (docs/results/paper.md).
name: orientation
title: "6D against Euler orientation: DextGen/ParallelJawCubeOrient-v2"
claim: "6D reaches 0.95 in 53-90 paper epochs (4.2M-7.2M env steps), Euler in 108-161 (8.6M-12.9M)"
figure: {threshold: true}
arms:
  - name: 6d
    config: configs/parallel_jaw_cube.yaml        # the paper's hyper-parameters
    env_id: DextGen/ParallelJawCubeOrient-v2
    env_kwargs: {orientation_repr: 6d, object_yaw_range: 0.05}
  - name: euler
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ParallelJawCubeOrient-v2
    env_kwargs: {orientation_repr: euler, object_yaw_range: 0.05}
scales:
  reduced:              # this 2-core machine: about 21 min per 1M env steps and arm, so 4.8M is about
    workers: 2          # 100 min per arm and seed (6.7 h for the four: several sessions; it resumes).
    seeds: [0, 1]       # The 6D arm, seed 0, reached 0.75 at tolerance pi after 2.8M and 1.29 rad by
    budget: 4800000     # 3.6M (docs/results/paper.md), so 2.4M would not reach the curriculum.
  full:                 # the paper's: 16 workers x (2 rollouts, batch 256), its seeds
    workers: 16
    hosts: 2
    seeds: [1, 50, 100, 150, 200]
    budget: 16000000    # 200 paper epochs
    set: {rollouts_per_worker: 2, envs_per_worker: 2, batch_size: 256}
