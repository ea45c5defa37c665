# Paper claim 4: the combination. ShadowHand with 7 eigengrasps carries a complex shape to a goal
# pose (position and orientation, with the curriculum): 0.95 after about 900 paper epochs.
name: shadow_mesh
title: "The combination: DextGen/ShadowMeshOrient-v2, 7 eigengrasps"
claim: "0.95 after about 900 paper epochs (72M env steps)"
figure: {threshold: true}
arms:
  - name: eigengrasps_7
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ShadowMeshOrient-v2
    env_kwargs: {n_eigengrasps: 7}
scales:
  reduced:
    workers: 2
    seeds: [0]
    budget: 2400000
  full:
    workers: 16
    hosts: 2
    seeds: [1, 50, 100, 150, 200]
    budget: 80000000    # 1000 paper epochs
    set: {rollouts_per_worker: 2, envs_per_worker: 2, batch_size: 256}
