# Gymnasium-Robotics FetchPickAndPlace through our trainer with the cube run's numbers
# (configs/parallel_jaw_cube.yaml; its comment explains them), at the cube target's budget of
# 1.6M env steps: a known pick-and-place task against which to read the cube's learning curve.
#
#   dextgen train --workers 2 --config configs/fetch_pick_and_place.yaml --seed 0 --out runs/fetch_pick_and_place_s0
#
name: fetch_pick_and_place
env_id: dextgen_ctrl.envs.fetch_compat:FetchPickAndPlace-v4
epochs: 20                  # 80k env steps each: the cube target budget of 1.6M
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
