# Issue 12 recipe: a latent that matters (per-sample KL, free bits, cyclical beta, sigma floor
# 0.5, z-only decoder input), action control (label dropout for guidance, relabelling, short
# prefixes), kinematic terms, a correction to the interpolation, augmentation.
# 2026-12-24 (docs/model.md): root velocities bridged by a constant (a fresh model is the
# world-space interpolation), relabelling only where <= 25 % is given, the prior fitted to
# the posterior outside the beta schedule, the requested-label term at 0.1 (it wrecked the
# reconstruction at lambda_c = 1: -log CL is 5-9 and the per-sample L1 terms are ~0.2).
kind: cvae
seed: 0
device: auto
data: {fps: 25, window: 64, stride: 16, cache: runs/cache, merge_synonyms: true, speeds: [0.8, 1.0, 1.2],
       holdout_styles: [childish, giant, old, sad]}
model: {channels: 64, latent_channels: 16, levels: 3, heads: 4, embed_dim: 32, actions: true,
        cross_attention: true, root_trajectory: true, root_representation: velocity, disc_channels: 64,
        concat_condition: false, residual: true, residual_root: constant}
loss: {lambda_kl: 1, lambda_ad: 1, lambda_m: 20, lambda_c: 1, mu: 0.5, sigma_min: 0.5, reduction: sample,
       beta_schedule: cyclical, beta_steps: 4000, free_bits: 0.5, lambda_bone: 10, lambda_floor: 10,
       recon_missing_only: true, lambda_prior: 20,
       lambda_relabel: 0.1}
train: {batch_size: 64, lr: 0.0004, max_steps: 40000, checkpoint_every: 1000, log_every: 50,
        out_dir: runs/bundled/cvae, classifier: runs/bundled/classifier/model.pt,
        label_dropout: 0.1, relabel: 0.25, relabel_max_given: 0.25, short_prefix: 0.15, mirror: 0.5, bone_scale: 0.1}
