# Issue 12 recipe: the loss classifier (merged vocabulary, style-disjoint split, mirroring).
# Trained by benchmarks/train_bundled.py (or: humotion train --config this file).
kind: classifier
seed: 1
device: auto
data: {fps: 25, window: 64, stride: 16, cache: runs/cache, merge_synonyms: true,
       holdout_styles: [childish, giant, old, sad]}
model: {classifier_channels: 16}
train: {batch_size: 64, lr: 0.001, max_steps: 3000, checkpoint_every: 500, out_dir: runs/bundled/classifier,
        mirror: 0.5}
