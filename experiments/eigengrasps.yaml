# Paper claim 3: on the ShadowHand sphere, 7 eigengrasps reach 0.9 and full joint control 0.8,
# after long plateaus near 0.5. The eigengrasps are the real human ones
# (robots/eigengrasps/shadow.json, from ContactPose grasps).
name: eigengrasps
title: "Eigengrasps: DextGen/ShadowSphere-v2, 7 eigengrasps against 20 joints"
claim: "7 eigengrasps reach 0.9, full joint control 0.8, after plateaus near 0.5"
arms:
  - name: eigengrasps_7
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ShadowSphere-v2
    env_kwargs: {n_eigengrasps: 7}
  - name: full_joints
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ShadowSphere-v2
scales:
  reduced:
    workers: 2
    seeds: [0]
    budget: 1600000
  full:
    workers: 16
    hosts: 2
    seeds: [1, 50, 100, 150, 200]
    budget: 64000000    # 800 paper epochs
    set: {rollouts_per_worker: 2, envs_per_worker: 2, batch_size: 256}
