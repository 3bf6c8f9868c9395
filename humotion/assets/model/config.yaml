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
  cache: /work/tmp/s14/train/cache
  merge_synonyms: true
  speeds:
  - 0.8
  - 1.0
  - 1.2
  holdout_styles:
  - childish
  - giant
  - old
  - sad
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
  concat_condition: false
  residual: true
  residual_root: constant
loss:
  lambda_kl: 1.0
  lambda_ad: 1.0
  lambda_m: 20.0
  lambda_c: 1.0
  mu: 0.5
  sigma_min: 0.5
  reduction: sample
  beta_schedule: cyclical
  beta_steps: 4000
  free_bits: 0.5
  lambda_bone: 10.0
  lambda_floor: 10.0
  recon_missing_only: true
  lambda_relabel: 0.1
  lambda_prior: 20.0
train:
  batch_size: 64
  lr: 0.0004
  betas:
  - 0.5
  - 0.999
  max_steps: 40000
  max_minutes: 1.0
  checkpoint_every: 1000
  log_every: 50
  out_dir: /work/tmp/s14/train/cvae
  classifier: /work/tmp/s14/train/classifier/model.pt
  threads: 1
  balance: 0.5
  progress: true
  amp: true
  label_dropout: 0.1
  relabel: 0.25
  relabel_max_given: 0.25
  short_prefix: 0.15
  mirror: 0.5
  bone_scale: 0.1
