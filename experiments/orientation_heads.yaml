# Claim 1 extended: the four orientation heads the authors' repository trains (6D, Euler angles,
# a quaternion, axis-angle: envs/parallel_jaw/flat_orient{,_euler,_quat,_axisangle}.py), on the
# cheap task, the palm reaching a goal pose (DextGen/ParallelJawReachOrient-v2), with the
# curriculum (tolerance from pi, /1.25 each time success >= 0.75, down to the 0.2 rad floor).
# The paper's argument for 6D (Zhou et al. 2019): every representation in 4 or fewer dimensions
# is discontinuous somewhere; this measures it against all three. What each head's entries mean,
# and what a zero quaternion or a zero rotation vector does: dextgen_ctrl/envs/orientation.py.
# Beyond the paper's own experiments (it compared 6D with Euler only: experiments/orientation.yaml,
# on the cube), so only the reduced scale.
name: orientation_heads
title: "6D, Euler, quaternion and axis-angle heads: DextGen/ParallelJawReachOrient-v2"
claim: "which heads reach the 0.2 rad floor, and how soon (the paper, after Zhou et al. 2019: 6D before Euler)"
figure: {threshold: true}
arms:
  - name: 6d
    config: configs/reach_orient_small.yaml
    env_id: DextGen/ParallelJawReachOrient-v2
    env_kwargs: {orientation_repr: 6d}
  - name: euler
    config: configs/reach_orient_small.yaml
    env_id: DextGen/ParallelJawReachOrient-v2
    env_kwargs: {orientation_repr: euler}
  - name: quat
    config: configs/reach_orient_small.yaml
    env_id: DextGen/ParallelJawReachOrient-v2
    env_kwargs: {orientation_repr: quat}
  - name: axisangle
    config: configs/reach_orient_small.yaml
    env_id: DextGen/ParallelJawReachOrient-v2
    env_kwargs: {orientation_repr: axisangle}
scales:
  reduced:
    workers: 2          # 4000 env steps an epoch with this config (2 workers x 2 rollouts x 20 cycles x 50)
    seeds: [0, 1]
    # The 6D head reached the floor after 75k-95k env steps on seeds 0 and 1 (the bf16/fp32
    # parity runs, docs/results/README.md); 240k (60 epochs) gives the other heads 2.5 times that.
    budget: 240000
    # every arm runs the whole budget (no early stop at 0.95), so the curves compare to the end
    set: {early_stop_success: null}
