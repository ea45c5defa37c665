# The fastest way to a grasp found on a 2-core machine (docs/results/time_to_grasp/): the
# small-machine config (configs/small_machine.yaml: the paper's cube config with batch 512 a
# worker) with half of the training episodes starting grasped (start_grasped: 0.5, the env's own
# scripted grasp makes the start; the HER paper trained pick-and-place the same way). Test and
# evaluation episodes are the plain task. Needs an env with a scripted grasp (the cube and sphere
# envs of every hand; a Reach task refuses it by name).
#
#   dextgen train --workers 2 --config configs/small_machine_grasped.yaml --seed 0 --out runs/cube_s0
name: small_machine_grasped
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
train_env_kwargs: {start_grasped: 0.5}   # the training envs only
