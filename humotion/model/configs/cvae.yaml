# The bundled synthesis model: unified CVAE with AAM, cross-attention, root trajectory.
# Train: humotion train --config humotion/model/configs/cvae.yaml
kind: cvae
seed: 0
data: {fps: 25, window: 64, stride: 16, cache: runs/cache}
model: {channels: 64, latent_channels: 16, levels: 3, heads: 4, embed_dim: 32, actions: true,
        cross_attention: true, root_trajectory: true, root_representation: velocity, disc_channels: 64}
loss: {lambda_kl: 20, lambda_ad: 1, lambda_m: 20, lambda_c: 1, mu: 0.5, sigma_min: 0.1}
train: {batch_size: 32, lr: 0.0004, max_steps: 100000, max_minutes: 75, checkpoint_every: 200,
        out_dir: runs/cvae, classifier: runs/classifier/model.pt}
