# Cube grasping, 30 epochs on 2 workers (a success curve, not a solved task, at this size).
name: cube_small
env_id: DextGen/ParallelJawCube-v2
epochs: 30
cycles: 20
rollouts_per_worker: 2
envs_per_worker: 2
n_batches: 40
batch_size: 256
test_episodes: 80
buffer_size: 500000
early_stop_success: 0.95
