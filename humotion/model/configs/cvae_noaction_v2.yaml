# Issue 12 recipe, the ablation without action labels (same data, latent and kinematic terms).
kind: cvae
seed: 0
device: auto
data: {fps: 25, window: 64, stride: 16, cache: runs/cache, merge_synonyms: true, speeds: [0.8, 1.0, 1.2],
       holdout_styles: [childish, giant, old, sad]}
model: {channels: 64, latent_channels: 16, levels: 3, heads: 4, embed_dim: 32, actions: false,
        cross_attention: true, root_trajectory: true, root_representation: velocity, disc_channels: 64,
        concat_condition: false, residual: true, residual_root: constant}
loss: {lambda_kl: 1, lambda_ad: 1, lambda_m: 20, lambda_c: 1, mu: 0.5, sigma_min: 0.5, reduction: sample,
       beta_schedule: cyclical, beta_steps: 4000, free_bits: 0.5, lambda_bone: 10, lambda_floor: 10,
       recon_missing_only: true, lambda_prior: 20}
train: {batch_size: 64, lr: 0.0004, max_steps: 40000, checkpoint_every: 1000, log_every: 50,
        out_dir: runs/bundled/cvae_noaction,
        short_prefix: 0.15, mirror: 0.5, bone_scale: 0.1}
