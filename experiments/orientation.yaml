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
  reduced:              # this 2-core machine: about 21 min per 1M env steps and arm, so 2.4M is about
    workers: 2          # 50 min per arm and seed (3.4 h for the four: more than one session; it resumes).
    seeds: [0, 1]       # The position task alone (tolerance pi) needs about 1.6-1.9M to 0.75 (the cube
    budget: 2400000     # runs), so a smaller budget would not reach the curriculum.
  full:                 # the paper's: 16 workers x (2 rollouts, batch 256), its seeds
    workers: 16
    hosts: 2
    seeds: [1, 50, 100, 150, 200]
    budget: 16000000    # 200 paper epochs
    set: {rollouts_per_worker: 2, envs_per_worker: 2, batch_size: 256}
