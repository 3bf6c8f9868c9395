# ST-GCN action classifier pre-trained on ground truth, used by the CVAE's classification
# loss (Eq. 10). Train: humotion train --config humotion/model/configs/classifier.yaml
kind: classifier
seed: 1
data: {fps: 25, window: 64, stride: 16, cache: runs/cache}
model: {classifier_channels: 16}
train: {batch_size: 64, lr: 0.001, max_steps: 1500, max_minutes: 8, checkpoint_every: 250, out_dir: runs/classifier}
