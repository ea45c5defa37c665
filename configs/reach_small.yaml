# Small, fast version of the paper's setup for DextGen/ParallelJawReach-v2 on this machine
# (target: success >= 0.95 within 5 epochs on 1 worker; measured here: cycles 10 -> 0.925 at
# epoch 5; cycles 20 -> 0.95 at epoch 2, 28 s, seed 0). Unlisted fields: paper defaults.
name: reach_small
env_id: DextGen/ParallelJawReach-v2
epochs: 5
cycles: 20
rollouts_per_worker: 2
envs_per_worker: 2
n_batches: 40
batch_size: 256
test_episodes: 40
buffer_size: 200000
