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
  - name: scratch
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/BarrettCylinder-v2
scales:
  reduced:
    workers: 2
    seeds: [0]
    budget: 800000
    budgets: {sphere: 1600000}
  full:
    workers: 16
    hosts: 2
    seeds: [1, 50, 100, 150, 200]
    budget: 56000000    # 700 paper epochs (scratch needs up to 688)
    budgets: {sphere: 24000000, pretrained: 24000000}
    set: {rollouts_per_worker: 2, envs_per_worker: 2, batch_size: 256}
