# The paper's parallel-jaw cube run (Dext-Gen, CoRL 2022; the authors' dextgen config), on 2 workers.
#
# The paper trains 16 workers, each with 2 rollouts and 40 updates of batch 256 per cycle; the
# gradients are averaged over the workers. Per cycle that is 1600 env steps and 40 updates of
# 16 x 256 = 4096 samples; an epoch (50 cycles) is 80k env steps and 2000 updates. We keep those
# global numbers on 2 workers: each worker steps 16 envs in lockstep (16 rollouts a cycle) and
# samples 2048 a batch, so the updates per env step, the samples per update and the epoch are
# the paper's. (2 workers with the paper's per-worker numbers would make 8x more updates per
# env step on 8x smaller batches, a different algorithm per env step.)
#
#   dextgen train --workers 2 --config configs/parallel_jaw_cube.yaml --seed 0 --out runs/parallel_jaw_cube_s0
name: parallel_jaw_cube
env_id: DextGen/ParallelJawCube-v2
epochs: 50                  # 80k env steps each; the paper reaches 0.75 in about 20 (1.6M)
cycles: 50
rollouts_per_worker: 16
envs_per_worker: 16
n_batches: 40
batch_size: 2048            # per worker: 2 x 2048 = the paper's 16 x 256
test_episodes: 160          # the paper's 16 workers x 10
early_stop_success: 0.95    # the authors' early stop
buffer_size: 1000000        # per worker, as the authors'
replay_k: 4
hidden: [256, 256, 256, 256]
lr_actor: 0.001
lr_critic: 0.001
gamma: 0.98
polyak_tau: 0.05
target_clip: auto           # [-1/(1-gamma), 0], as the authors' code
action_l2: 0.0              # the authors' code: no L2 on the actions
preact_reg: 1.0             # the authors' action_norm, on the orientation head's pre-activations
noise_eps: 0.2
random_eps: 0.3
clip_obs: 5.0
