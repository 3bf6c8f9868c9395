# Issue 12 recipe: the independent evaluation classifier, trained to convergence (no time cap).
kind: classifier
seed: 7
device: auto
data: {fps: 25, window: 64, stride: 16, cache: runs/cache, merge_synonyms: true,
       holdout_styles: [childish, giant, old, sad]}
model: {classifier_channels: 32}
train: {batch_size: 64, lr: 0.001, max_steps: 8000, checkpoint_every: 500, out_dir: runs/bundled/classifier_eval,
        mirror: 0.5}
