# Paper claim 2: a BarrettHand agent pre-trained on a sphere starts near 0.7 on a new object and
# reaches 0.95 in 160-277 paper epochs, against 407-688 from scratch. The new object here is the
# cylinder. The pre-trained arm starts from the sphere run of the same seed (--init-from: its
# networks and normalisers).
name: pretraining
title: "Pre-training: DextGen/BarrettSphere-v2 to DextGen/BarrettCylinder-v2"
claim: "pre-trained starts near 0.7 and reaches 0.95 in 160-277 paper epochs; scratch in 407-688"
arms:
  - name: sphere
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
  - name: pretrained
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettCylinder-v2
    init_from: sphere
  # The sphere with half of the training episodes starting grasped (start_grasped: the HER
  # paper's exploration aid; test episodes are the plain task). The plain sphere run rolls the
  # sphere to table goals and never lifts it (docs/results/paper.md); this arm tests whether
  # that plateau is one of exploration.
  - name: sphere_grasped
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettSphere-v2
    set: {train_env_kwargs: {start_grasped: 0.5}}
  - name: scratch
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettCylinder-v2
scales:
  reduced:
    workers: 2
    seeds: [0]
    budget: 800000
    budgets: {sphere: 1600000, sphere_grasped: 1600000}
  full:
    workers: 16
    hosts: 2
    seeds: [1, 50, 100, 150, 200]
    budget: 56000000    # 700 paper epochs (scratch needs up to 688)
    budgets: {sphere: 24000000, sphere_grasped: 24000000, pretrained: 24000000}
    set: {rollouts_per_worker: 2, envs_per_worker: 2, batch_size: 256}
