name: parallel_jaw_cube
env_id: DextGen/ParallelJawCylinder-v2
env_kwargs: {}
seed: 0
device: cpu
threads: 0
grad_reduce: auto
epochs: 30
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
compile: true
curriculum_start: 3.141592653589793
curriculum_factor: 1.25
curriculum_success: 0.75
curriculum_floor: 0.2
checkpoint_replay: true
tensorboard: true
progress: true
made_by:
- recorded_afterwards: 'issue 29: this run predates made_by; only what git history shows is filled in'
  added_in_commit: 291530e4a5de3cd0dffc3750f1ba8b013c2d095f
  added_utc: '2026-12-17T04:18:22Z'
  metrics_changed_in:
  - 291530e4a5de3cd0dffc3750f1ba8b013c2d095f
  - 693371307dced5f913330e94a4634e8e1b3054f3
  - c79752bad5d356ccf5239441c88128070a284dca
  cpu_model: not recorded
  native_bf16: not recorded
  precision: not recorded
  commit: not recorded
  workers: not recorded
