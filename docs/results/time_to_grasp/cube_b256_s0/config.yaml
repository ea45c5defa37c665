name: parallel_jaw_cube
env_id: DextGen/ParallelJawCube-v2
env_kwargs: {}
train_env_kwargs: {}
seed: 0
device: cpu
threads: 0
grad_reduce: auto
epochs: 60
cycles: 50
rollouts_per_worker: 16
envs_per_worker: 16
n_batches: 40
batch_size: 256
test_episodes: 160
episode_length: 0
early_stop_success: 0.95
time_limit_s: 2700.0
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
progress: false
made_by:
- started_utc: '2026-12-22T13:30:27Z'
  start_epoch: 0
  workers: 2
  cpu_model: AMD EPYC
  cpus: 2
  native_bf16: false
  torch: 2.13.0+cpu
  commit: 2f0097bd6216e67352f6ffc52e469e1ae3c66d51+dirty
  precision: fp32
  precision_reason: 'fp32: auto, and this CPU (AMD EPYC) has no native bf16 products'
  init_from: null
  resume: null
