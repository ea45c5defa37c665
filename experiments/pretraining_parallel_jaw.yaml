# Paper claim 2 on the parallel jaw: the fallback that the experiments issue names for when the
# BarrettHand does not learn the sphere within the budget (ours: 0.45 after 3.2M env steps,
# docs/results/paper.md). A parallel-jaw agent pre-trained on the sphere against one from
# scratch, on the cylinder. The pre-trained arm starts from the sphere run of the same seed
# (--init-from: its networks and normalisers).
name: pretraining_parallel_jaw
title: "Pre-training, parallel jaw: DextGen/ParallelJawSphere-v2 to DextGen/ParallelJawCylinder-v2"
claim: "pre-trained starts near 0.7 and reaches 0.95 in 160-277 paper epochs; scratch in 407-688 (the paper's BarrettHand)"
arms:
  - name: sphere
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ParallelJawSphere-v2
  - name: pretrained
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ParallelJawCylinder-v2
    init_from: sphere
  - name: scratch
    config: configs/parallel_jaw_cube.yaml
    env_id: DextGen/ParallelJawCylinder-v2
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
