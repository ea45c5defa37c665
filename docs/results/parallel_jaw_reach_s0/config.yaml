name: reach_small
env_id: DextGen/ParallelJawReach-v2
env_kwargs: {}
seed: 0
device: cpu
threads: 1
grad_reduce: auto
epochs: 8
cycles: 20
rollouts_per_worker: 2
envs_per_worker: 2
n_batches: 40
batch_size: 256
test_episodes: 40
episode_length: 0
early_stop_success: null
time_limit_s: 0.0
buffer_size: 200000
replay_k: 4.0
hidden:
- 256
- 256
- 256
- 256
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
norm_eps: 0.01
precision: auto
curriculum_start: 3.141592653589793
curriculum_factor: 1.25
curriculum_success: 0.75
curriculum_floor: 0.2
checkpoint_replay: true
tensorboard: true
progress: false
made_by:
- recorded_afterwards: 'issue 29: this run predates made_by; only what git history shows is filled in'
  added_in_commit: 39dabe373132b4c6eba6ed24d4aa508afc170dc4
  added_utc: '2026-12-16T09:48:46Z'
  metrics_changed_in:
  - 39dabe373132b4c6eba6ed24d4aa508afc170dc4
  - 088858bfe4c4b2fdeec9931cd07f66e8dc892099
  cpu_model: not recorded
  native_bf16: not recorded
  precision: not recorded
  commit: not recorded
  workers: not recorded
