# The independent evaluation classifier (FID, IS, Diversity, action accuracy): same family,
# wider, another seed, trained separately on ground truth -- never seen by the CVAE.
kind: classifier
seed: 7
data: {fps: 25, window: 64, stride: 16, cache: runs/cache}
model: {classifier_channels: 32}
train: {batch_size: 64, lr: 0.001, max_steps: 2000, max_minutes: 15, checkpoint_every: 250, out_dir: runs/classifier_eval}
