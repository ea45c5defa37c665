name: parallel_jaw_cube
env_id: DextGen/ParallelJawCube-v1
env_kwargs:
  orientation_control: false
seed: 0
device: cpu
threads: 0
grad_reduce: auto
epochs: 13
cycles: 50
rollouts_per_worker: 16
envs_per_worker: 16
n_batches: 40
batch_size: 2048
test_episodes: 160
episode_length: 0
early_stop_success: 0.95
time_limit_s: 0.0
buffer_size: 1000000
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
  added_in_commit: 7910f487c521d64f127fb3b5e289398559677459
  added_utc: '2026-12-16T10:14:18Z'
  metrics_changed_in:
  - 7910f487c521d64f127fb3b5e289398559677459
  cpu_model: not recorded
  native_bf16: not recorded
  precision: not recorded
  commit: not recorded
  workers: not recorded
