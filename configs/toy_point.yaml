# The toy 2D point-reaching env shipped for smoke tests (policies/toy_env.py): seconds.
name: toy_point
env_id: policies.toy_env:PointGoal-v0
epochs: 10
cycles: 10
rollouts_per_worker: 2
envs_per_worker: 2
n_batches: 20
batch_size: 128
test_episodes: 20
buffer_size: 20000
hidden: [64, 64]
