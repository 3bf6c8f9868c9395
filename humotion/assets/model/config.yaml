# Training config of cvae.pt, as validated when it was trained.
kind: cvae
seed: 0
device: cpu
data:
  root: null
  datasets:
  - cmu
  - bandai1
  - bandai2
  fps: 25.0
  window: 64
  stride: 16
  min_frames: 24
  max_clips_per_action: null
  cache: /work/runs/cache
model:
  channels: 64
  latent_channels: 16
  levels: 3
  heads: 4
  embed_dim: 32
  actions: true
  cross_attention: true
  root_trajectory: true
  root_representation: velocity
  disc_channels: 64
  classifier_channels: 16
loss:
  lambda_kl: 20.0
  lambda_ad: 1.0
  lambda_m: 20.0
  lambda_c: 1.0
  mu: 0.5
  sigma_min: 0.1
train:
  batch_size: 32
  lr: 0.0004
  betas:
  - 0.5
  - 0.999
  max_steps: 100000
  max_minutes: 97
  checkpoint_every: 200
  log_every: 10
  out_dir: /work/runs/cvae
  classifier: /work/runs/classifier/model.pt
  threads: 1
  balance: 0.5
  progress: true
