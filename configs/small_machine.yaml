# The cube (and any grasp task) on a small machine without native bf16: the paper's
# parallel-jaw config with the per-worker batch cut from 2048 to 512. Everything else is
# configs/parallel_jaw_cube.yaml's (16 rollouts and 40 updates a worker per cycle, an 80k-step
# epoch on 2 workers).
#
# On such a CPU (AMD EPYC, fp32) the update is most of an epoch and its cost scales with the
# batch: 2 workers train 927 env steps/s against 316 at batch 2048. It needs more env steps to
# the same success (0.75 at 2.2-2.4M against 1.6-1.8M) but reaches it sooner on the clock, with
# native bf16 too: the measurements and what bounds them are in docs/results/time_to_grasp/.
# For the paper's experiments use configs/parallel_jaw_cube.yaml.
#
#   dextgen train --workers 2 --config configs/small_machine.yaml --seed 0 --out runs/cube_fast_s0
name: small_machine
env_id: DextGen/ParallelJawCube-v2
epochs: 50                  # 80k env steps each
cycles: 50
rollouts_per_worker: 16
envs_per_worker: 16
n_batches: 40
batch_size: 512             # per worker (the paper's config: 2048, i.e. its global 16 x 256)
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
