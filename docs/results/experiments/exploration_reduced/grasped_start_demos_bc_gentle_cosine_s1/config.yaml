name: parallel_jaw_cube
env_id: DextGen/BarrettSphere-v2
env_kwargs: {}
train_env_kwargs:
  start_grasped: 0.5
seed: 1
device: cpu
threads: 0
grad_reduce: auto
epochs: 30
cycles: 50
rollouts_per_worker: 16
envs_per_worker: 16
n_batches: 40
batch_size: 512
test_episodes: 160
episode_length: 0
early_stop_success: 0.95
time_limit_s: 0.0
buffer_size: 1000000
replay_k: 4.0
replay_priority: uniform
energy_clip: 0.5
demos: experiments/demos/barrett_sphere_100.npz
demo_batch: 128
hidden:
- 256
- 256
- 256
- 256
lr_actor: 0.001
lr_critic: 0.001
lr_schedule: cosine
lr_final: 0.1
lr_decay_start: 0.5
gamma: 0.98
polyak_tau: 0.05
target_clip: auto
action_l2: 0.0
preact_reg: 1.0
noise_eps: 0.1
noise_type: gaussian
ou_theta: 0.15
random_eps: 0.1
head_noise:
  hand: 0.0
bc_weight: 1.0
q_filter: true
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
- started_utc: '2026-12-24T06:34:43Z'
  start_epoch: 0
  workers: 2
  grad_reduce: shm
  cpu_model: AMD EPYC
  cpus: 2
  native_bf16: true
  torch: 2.13.0+cpu
  commit: 09df7e3ecb7a843d2b8827377d8a0261a1e58782
  precision: bf16
  precision_reason: 'bf16: auto, and this CPU (AMD EPYC) multiplies bf16 natively
    (amx_bf16 or avx512_bf16)'
  init_from: null
  resume: null
