# The cube (and any grasp task) on a small machine: the paper's parallel-jaw config with the
# per-worker batch cut from 2048 to 256. Everything else is configs/parallel_jaw_cube.yaml's
# (16 rollouts and 40 updates per worker per cycle, an 80k-step epoch on 2 workers).
#
# The update is most of an epoch's time on a CPU without native bf16, and its cost scales with
# the batch: on an AMD EPYC (fp32) 2 workers train 1376 env steps/s against 316 for batch 2048
# (docs/results/time_to_grasp/). What that costs in env steps to a grasp, and the wall-clock
# that results, is measured there; configs/parallel_jaw_cube.yaml stays the paper's experiments.
#
#   dextgen train --workers 2 --config configs/small_machine.yaml --seed 0 --out runs/cube_fast_s0
name: small_machine
env_id: DextGen/ParallelJawCube-v2
epochs: 50                  # 80k env steps each
cycles: 50
rollouts_per_worker: 16
envs_per_worker: 16
n_batches: 40
batch_size: 256             # per worker (the paper's 2 x 2048 = 16 x 256 averaged); 2 x 256 here
test_episodes: 160
early_stop_success: 0.95
buffer_size: 1000000        # per worker, as the authors'
replay_k: 4
hidden: [256, 256, 256, 256]
lr_actor: 0.001
lr_critic: 0.001
gamma: 0.98
polyak_tau: 0.05
target_clip: auto
action_l2: 0.0
preact_reg: 1.0
noise_eps: 0.2
random_eps: 0.3
clip_obs: 5.0
