name: parallel_jaw_cube
env_id: DextGen/ParallelJawCubeOrient-v2
env_kwargs:
  orientation_repr: 6d
  object_yaw_range: 0.05
seed: 1
device: cpu
threads: 0
grad_reduce: auto
epochs: 60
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
progress: true
made_by:
- recorded_afterwards: 'issue 29: this run predates made_by; only what git history shows is filled in'
  added_in_commit: cb9a7fb458936b31e407a565330fc67cb738188a
  added_utc: '2026-12-16T22:26:35Z'
  metrics_changed_in:
  - cb9a7fb458936b31e407a565330fc67cb738188a
  cpu_model: not recorded
  native_bf16: not recorded
  precision: not recorded
  commit: not recorded
  workers: not recorded
