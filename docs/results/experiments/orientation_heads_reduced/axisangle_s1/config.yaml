name: reach_orient_small
env_id: DextGen/ParallelJawReachOrient-v2
env_kwargs:
  orientation_repr: axisangle
train_env_kwargs: {}
seed: 1
device: cpu
threads: 0
grad_reduce: auto
epochs: 30
cycles: 20
rollouts_per_worker: 2
envs_per_worker: 2
n_batches: 40
batch_size: 256
test_episodes: 80
episode_length: 0
early_stop_success: null
time_limit_s: 0.0
buffer_size: 500000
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
progress: true
made_by:
- started_utc: '2026-12-24T00:21:10Z'
  start_epoch: 0
  workers: 2
  grad_reduce: shm
  cpu_model: AMD EPYC
  cpus: 2
  native_bf16: true
  torch: 2.13.0+cpu
  commit: 2f8c939d4b436da9ca0b4e7fa59e3e78745b9466
  precision: bf16
  precision_reason: 'bf16: auto, and this CPU (AMD EPYC) multiplies bf16 natively
    (amx_bf16 or avx512_bf16)'
  init_from: null
  resume: null
