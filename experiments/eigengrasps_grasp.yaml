# Paper claim 3 on grasps that lift: the ShadowHand through 7 human eigengrasps against its 20
# joints, every arm with the exploration aid that made the BarrettHand lift
# (docs/results/exploration.md): half of the training episodes start grasped, and scripted
# demonstrations with a BC loss behind a Q-filter. The plain recipe's arms
# (experiments/eigengrasps.yaml) only push the sphere. The eigengrasp arm's script grasps in
# eigengrasp weights (dextgen_ctrl/eigen_grasp.py, docs/results/shadow_eigen_grasp.md); the
# 20-joint arm's is the per-actuator pinch. The aid departs from the paper's recipe.
#
# The demonstrations, seeds apart from the training and test episodes' (only successes kept):
#   dextgen demos --env DextGen/ShadowSphere-v2 --env-kwargs '{"n_eigengrasps": 7}' --episodes 150 --seed 100000 --out experiments/demos/shadow_sphere_eig7.npz
#   dextgen demos --env DextGen/ShadowSphere-v2 --episodes 150 --seed 100000 --out experiments/demos/shadow_sphere_joints.npz
name: eigengrasps_grasp
title: "Eigengrasps with grasps that lift: DextGen/ShadowSphere-v2, 7 eigengrasps against 20 joints (grasped starts + demonstrations)"
claim: "7 eigengrasps reach 0.9, full joint control 0.8, after plateaus near 0.5"
arms:
  - name: eigengrasps_7
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ShadowSphere-v2
    env_kwargs: {n_eigengrasps: 7}
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/shadow_sphere_eig7.npz, precision: fp32}
  # the eigengrasp arm with the palm's noise cut to what the scripted pinch survives (Gaussian
  # 0.05, no random actions: 0.575 success, half the high goals held, where the trainer's 0.2 /
  # 0.3 holds none; docs/results/grasp_noise_probe/), the hand's noise off
  - name: eigengrasps_7_gentle
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ShadowSphere-v2
    env_kwargs: {n_eigengrasps: 7}
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/shadow_sphere_eig7.npz, head_noise: {hand: 0.0}, noise_eps: 0.05, random_eps: 0.0}
  # the same, its learning rates held for half the epochs, then cosine down to 0.1x (as exploration.yaml's
  # grasped_start_demos_bc_gentle_cosine)
  - name: eigengrasps_7_gentle_cosine
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ShadowSphere-v2
    env_kwargs: {n_eigengrasps: 7}
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/shadow_sphere_eig7.npz, head_noise: {hand: 0.0}, noise_eps: 0.05, random_eps: 0.0, lr_schedule: cosine, lr_decay_start: 0.5, lr_final: 0.1}
  - name: full_joints
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ShadowSphere-v2
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/shadow_sphere_joints.npz, precision: fp32}
  # the 20-joint arm with the same gentle noise as eigengrasps_7_gentle (the pair of claim 3 with that option)
  - name: full_joints_gentle
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ShadowSphere-v2
    set: {train_env_kwargs: {start_grasped: 0.5}, demos: experiments/demos/shadow_sphere_joints.npz, head_noise: {hand: 0.0}, noise_eps: 0.05, random_eps: 0.0}
scales:
  reduced:
    workers: 2
    seeds: [0]
    budget: 800000
    # batch 512 a worker, as experiments/exploration.yaml (docs/results/time_to_grasp/)
    set: {batch_size: 512}
  full:
    workers: 16
    hosts: 2
    seeds: [1, 50, 100, 150, 200]
    budget: 64000000    # 800 paper epochs
    set: {rollouts_per_worker: 2, envs_per_worker: 2, batch_size: 256}
