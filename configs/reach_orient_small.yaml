# Orientation reaching with the 6D head and the angle curriculum, sized for 2 workers here.
# For the Euler comparison add: --env-kwargs '{"orientation_repr": "euler"}'
name: reach_orient_small
env_id: DextGen/ParallelJawReachOrient-v2
epochs: 30
cycles: 20
rollouts_per_worker: 2
envs_per_worker: 2
n_batches: 40
batch_size: 256
test_episodes: 80
buffer_size: 500000
