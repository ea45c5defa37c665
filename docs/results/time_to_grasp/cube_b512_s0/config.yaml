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
batch_size: 512
test_episodes: 160
episode_length: 0
early_stop_success: 0.95
time_limit_s: 840.0
buffer_size: 1000000
replay_k: 4.0
replay_priority: uniform
energy_clip: 0.5
demos: null
demo_batch: 128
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
noise_type: gaussian
ou_theta: 0.15
random_eps: 0.3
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
progress: false
made_by:
- started_utc: '2026-12-22T13:59:48Z'
  start_epoch: 0
  workers: 2
  grad_reduce: shm
  cpu_model: AMD EPYC
  cpus: 2
  native_bf16: false
  torch: 2.13.0+cpu
  commit: e5a185ffe7e3b192cd6eefabaa2475cb426d62ca
  precision: fp32
  precision_reason: 'fp32: auto, and this CPU (AMD EPYC) has no native bf16 products'
  init_from: null
  resume: null
- started_utc: '2026-12-22T14:35:15Z'
  start_epoch: 21
  workers: 2
  grad_reduce: shm
  cpu_model: AMD EPYC
  cpus: 2
  native_bf16: false
  torch: 2.13.0+cpu
  commit: 3b92fea3fd7c3991374da20ee53096838349d5a2+dirty
  precision: fp32
  precision_reason: 'fp32: auto, and this CPU (AMD EPYC) has no native bf16 products'
  init_from: null
  resume: /work/runs/ttg_b512_s0
