# DDPG + HER, the paper's defaults (Dext-Gen, CoRL 2022, appendix C; HER baselines).
# Every field of policies.config.TrainConfig (its sections' too) may appear here; CLI flags override.
name: ddpg_her
env_id: DextGen/ParallelJawReach-v2
env_kwargs: {}
seed: 0
device: cpu
threads: 0

# loop: epochs x cycles x (rollouts per worker, then n_batches optimisation steps)
epochs: 50
cycles: 50
rollouts_per_worker: 2
envs_per_worker: 2          # env instances stepped in lockstep per worker
n_batches: 40
batch_size: 256
test_episodes: 160          # greedy episodes per epoch, in total over the workers
episode_length: 0           # 0 = the env's max_episode_steps
early_stop_success: 0.95

# replay (HER "future" strategy, k = 4 -> 80 % relabelled)
buffer_size: 1000000
replay_k: 4

# networks and DDPG
hidden: [256, 256, 256, 256]
lr_actor: 0.001
lr_critic: 0.001
lr_schedule: constant   # or cosine: both rates fall to lr_final times theirs by the last epoch
lr_final: 0.1
lr_decay_start: 0.0   # the share of the epochs before the cosine begins
gamma: 0.98
polyak_tau: 0.05
target_clip: auto           # [-1/(1-gamma), 0]; the paper's alternative: [-200, 200]
action_l2: 0.0              # none, as the authors' code (an L2 on every output pulls the gripper half-closed)
preact_reg: 1.0             # on the orientation head's pre-activations (the authors' action_norm)
noise_eps: 0.2
random_eps: 0.3
clip_obs: 5.0
norm_eps: 0.01

# orientation curriculum (Orient tasks: envs with an angle_threshold attribute)
curriculum_start: 3.141592653589793
curriculum_factor: 1.25
curriculum_success: 0.75
curriculum_floor: 0.2

checkpoint_replay: true
tensorboard: true
progress: true
