#!/usr/bin/env python3
"""Would a learned encoder raise the synthetic scenes' feature ceiling? A measurement, not a method.

Trains a small CNN for semantic segmentation on the synthetic training scenes' labels (the
inlier classes only: it never sees an outlier or an anomaly, as ESPNetv2 never saw one on
Cityscapes), then writes its stride-8 features per cell in bench/cell_features's format, with
the label and anomaly-fraction columns taken from cell_features' own files so that both agree
cell for cell: OUT_{train,test}.f32 with the learned channels alone and
OUT_concat_{train,test}.f32 with them appended to the cell_features channels (hand-made and
learned together). bench/feature_ceiling.py then scores them.

  ./build/bench/cell_features --data=synthetic:train --out=/tmp/train.f32 --images_out=/tmp/train
  ./build/bench/cell_features --data=synthetic:test --out=/tmp/test.f32 --images_out=/tmp/test
  /usr/bin/python3 bench/scene_cnn_ceiling.py /tmp/train /tmp/test /tmp/train.f32 /tmp/test.f32 \
      --channels 34 --out /tmp/cnn
  /usr/bin/python3 bench/feature_ceiling.py /tmp/cnn_train.f32 /tmp/cnn_test.f32 --channels 64 \
      --cells 2048 --fit_cells 60000
  /usr/bin/python3 bench/feature_ceiling.py /tmp/cnn_concat_train.f32 /tmp/cnn_concat_test.f32 \
      --channels 98 --cells 2048 --fit_cells 60000

The CNN: seven 3 x 3 conv -> BatchNorm -> ReLU layers, widths W/4, W/4, W/2, W/2, W, W, W, the
first, third and fifth with stride 2 (stride 8 in all), a 1 x 1 conv to the 19 Cityscapes
classes, logits upsampled bilinearly, cross-entropy ignoring 255; AdamW (lr 2e-3, decay 1e-4)
with a one-cycle schedule, batch 8, horizontal flips, seed 0. Needs Debian's python3-torch.
"""
import argparse
import glob
import os

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image


def load(folder):
    n = len(glob.glob(os.path.join(folder, "*_img.png")))
    images = np.stack([np.array(Image.open(f"{folder}/{i}_img.png")) for i in range(n)])
    labels = np.stack([np.array(Image.open(f"{folder}/{i}_lab.png")) for i in range(n)])
    return torch.tensor(images).permute(0, 3, 1, 2).float() / 255, torch.tensor(labels).long()


def make_cnn(width):
    def layer(cin, cout, stride):
        return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU())

    w = width
    return nn.Sequential(layer(3, w // 4, 2), layer(w // 4, w // 4, 1), layer(w // 4, w // 2, 2),
                         layer(w // 2, w // 2, 1), layer(w // 2, w, 2), layer(w, w, 1), layer(w, w, 1))


def train(cnn, x, y, epochs, batch):
    head = nn.Conv2d(cnn[-1][0].out_channels, 19, 1)
    params = list(cnn.parameters()) + list(head.parameters())
    opt = torch.optim.AdamW(params, 2e-3, weight_decay=1e-4)
    steps_per_epoch = len(x) // batch
    schedule = torch.optim.lr_scheduler.OneCycleLR(opt, 2e-3, total_steps=epochs * steps_per_epoch)
    for epoch in range(epochs):
        order = torch.randperm(len(x))
        for b in range(steps_per_epoch):
            idx = order[b * batch:(b + 1) * batch]
            xb, yb = x[idx], y[idx]
            if torch.rand(1) < 0.5:
                xb, yb = xb.flip(3), yb.flip(2)
            logits = F.interpolate(head(cnn(xb)), size=yb.shape[1:], mode="bilinear", align_corners=False)
            loss = F.cross_entropy(logits, yb, ignore_index=255)
            opt.zero_grad()
            loss.backward()
            opt.step()
            schedule.step()
        print(f"epoch {epoch}: cross-entropy {loss.item():.4f}", flush=True)


def write(cnn, x, cells_file, channels, out, split):
    rows = np.fromfile(cells_file, np.float32).reshape(-1, channels + 2)
    with torch.no_grad():
        f = torch.cat([cnn(x[i:i + 10]) for i in range(0, len(x), 10)])
    learned = f.permute(0, 2, 3, 1).reshape(-1, f.shape[1]).numpy()
    if len(learned) != len(rows):
        raise SystemExit(f"{cells_file}: {len(rows)} cells, the CNN gives {len(learned)}")
    for name, parts in ((f"{out}_{split}.f32", [rows[:, :2], learned]),
                        (f"{out}_concat_{split}.f32", [rows, learned])):
        a = np.concatenate(parts, 1).astype(np.float32)
        a.tofile(name)
        print(f"{name}: {len(a)} cells x {a.shape[1] - 2} channels")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("train_images")
    p.add_argument("test_images")
    p.add_argument("train_cells")
    p.add_argument("test_cells")
    p.add_argument("--channels", type=int, required=True, help="C of the cell_features files")
    p.add_argument("--out", required=True, help="prefix of the four output files")
    p.add_argument("--width", type=int, default=64)
    p.add_argument("--epochs", type=int, default=20)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args()
    torch.manual_seed(0)
    torch.set_num_threads(a.threads)
    x_train, y_train = load(a.train_images)
    x_test, _ = load(a.test_images)
    mean, std = x_train.mean((0, 2, 3), keepdim=True), x_train.std((0, 2, 3), keepdim=True)
    cnn = make_cnn(a.width)
    train(cnn, (x_train - mean) / std, y_train, a.epochs, a.batch)
    cnn.eval()
    write(cnn, (x_train - mean) / std, a.train_cells, a.channels, a.out, "train")
    write(cnn, (x_test - mean) / std, a.test_cells, a.channels, a.out, "test")


if __name__ == "__main__":
    main()
