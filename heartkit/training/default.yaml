# heartkit default training config (CPU, 2 cores). Every value the trainer reads is here;
# `heartkit train --config MY.yaml` overrides any subset, `--set section.key=value` one value.
# Relative paths are relative to the working directory. The resolved config (every model and
# loss field included, paths absolute) is saved in the run folder as config.yaml.

data:
  train: data/train           # folder searched for cases (folders holding image_name), or a list
  val: data/val               # same, for validation each epoch; null = none (monitor the train loss)
  size: 64                    # voxels per axis of the model's input cube (= model.input_size)
  fit: max                    # cube covers the image's longest extent (max) or the mean one (mean)
  modality: null              # ct | mr for every case; null = each case's subject.json
  image_name: image.nii.gz    # file names in a case folder, or patterns with one '*' (*_image.nii.gz); a folder
                              # without image_name files is read as the flat layout <id>_image.nii.gz, <id>_label.nii.gz
  label_name: label.nii.gz
  truth_name: truth.vtp       # ground-truth surfaces (world mm); absent = made from the labels
  max_points: 4000            # ground-truth points kept per case (fixed subset); null = all
  cache_dir: null             # on-disk cache of read cases; null = memory only
  num_workers: 0              # DataLoader workers (0 = in the training process, deterministic)

augment:                      # Kong & Shadden 2022; grid units = fractions of the cube's half-width
  enabled: true
  intensity_scale: [0.9, 1.1]
  intensity_shift: [-0.1, 0.1]
  affine_prob: 1.0
  scale: [0.9, 1.05]          # the original: 0.75-1 on real scans; phantoms already fill the cube
  rotation_deg: 5.0
  shear: 0.05
  translation: 0.05
  elastic_prob: 0.5
  elastic_points: 8           # control points per axis of the B-spline warp
  elastic_sigma: 0.03         # control displacement std, grid units (~1 voxel at 64^3)
  crop_prob: 0.25
  crop_start: [0.0, 0.3333]   # kept box starts in the first third of each axis ...
  crop_end: [0.75, 1.0]       # ... and ends in the last quarter (ground truth stays uncropped)

space: templates/wh_space.npz # the DeformationSpace (.npz) the model deforms

model:                        # heartkit.nn.ModelConfig fields (input_size comes from data.size)
  in_channels: 1
  encoder_widths: [8, 16, 32, 64, 128]
  dropout: 0.3
  seg_head: true
  seg_classes: 1              # 1: heart occupancy (the paper's head); 8: background + the 7 structures
  decoder_widths: [32, 16, 8, 4]
  deep_supervision: true
  fourier_features: 192
  fourier_sigma: 1.0
  fourier_seed: 0
  gcn_hidden: [64, 32, 16]
  gcn_bridge: [48, 24]
  gcn_res_blocks: 4
  cheb_order: 1
  handle_counts: [75, 75, 600]
  block_levels: [[3, 4], [2, 3], [0, 1, 2]]
  displacement_scale: 0.1

loss:                         # heartkit.losses.LossConfig fields (Kong & Shadden 2022)
  point_exponent: 0.3         # per structure: (10 P)^0.3 (10 N)^0.46 + 20 caps
  normal_exponent: 0.46
  combine_scale: 10.0
  weight_V: 0.5               # the handle mesh V = W P ...
  weight_S: 0.5               # ... and the per-vertex mesh S
  consistency: 0.5            # ||S - V||^2 (the original meant it on; 0 turns it off)
  wall_weight: 2.0            # extra weight of the vessel-wall faces next to caps
  bbox_mask: true             # ignore predicted faces outside the GT box (clipped ground truth)
  cap_weight: 20.0
  cap_coplanar_weight: 1.0
  cap_orthogonal_weight: 0.5
  block_weights: [1.0, 1.0, 2.0]
  seg_weight: 100.0           # segmentation (BCE + 1 - soft Dice) relative to the mesh losses
  seg_level_weights: [1.0, 0.5, 0.25]  # deep supervision, full resolution first
  volume_weight: 0.0          # heartkit's: weight of each structure's |vol(mesh)/vol(truth) - 1| (0 = the paper's loss)

optim:
  lr: 1.0e-3                  # Adam (the paper: 1e-3 for the whole-heart task)
  betas: [0.9, 0.999]
  weight_decay: 0.0
  grad_clip: 10.0             # max gradient norm; null = no clipping

scheduler:
  kind: plateau               # plateau: ReduceLROnPlateau on the monitored value, checked each epoch;
                              # cosine: per-step cosine decay to min_lr over the budget (max_steps,
                              # max_minutes or epochs, whichever runs out first; heartkit/training/schedule.py)
  warmup_steps: 0             # cosine: linear warm-up over this many optimiser steps
  factor: 0.5                 # plateau: halve ...
  patience: 5                 # plateau: ... after this many epochs without improvement
  min_lr: 1.0e-5
  threshold: 1.0e-4           # relative improvement that counts (for the schedule and early stopping)

train:
  epochs: 60
  batch_size: 1               # per process (torchrun: effective batch = processes x batch_size)
  early_stopping: 15          # stop after this many epochs without improvement; null = never
  monitor: val_loss           # val_loss | val_dice | train_loss (val_* fall back to train_loss without data.val)
  seed: 0                     # model init, sample order, augmentation, dropout
  init: null                  # fine-tune: start from this checkpoint's weights (best.pt, last.pt, model.pt;
                              # = --init); optimiser, schedule and steps start fresh; null = random init
  device: auto                # auto (CUDA when present) | cpu | cuda | cuda:N
  num_threads: 2              # torch intra-op threads (per process: divided among local processes)
  channels_last: true         # CPU: channels-last 3D tensors for the CNN (oneDNN convolutions, ~1.2-1.4x faster steps)
  deterministic: true         # torch.use_deterministic_algorithms (bitwise-reproducible resume on CPU)
  checkpoint_every: 0         # also checkpoint every N optimiser steps (0 = at epoch ends only)
  snapshot_steps: []          # also keep step_NNNNNN.pt after each of these optimiser steps (learning curves)
  val_dice: true              # whole-heart Dice of the last block's S on the validation cases
  val_every: 1                # validate after every N-th epoch (and always after the last); the monitor,
                              # the plateau schedule and early stopping count validated epochs only
  max_steps: null             # stop after this many optimiser steps in all (smoke tests); null = no limit
  max_minutes: null           # wall-clock budget of the training loop (checked after each step); null = none
  seg_stage: 0.0              # the first stage, as a fraction of the budget (max_steps, else max_minutes): the encoder
                              # and the 8-class head trained alone on the UNet's loss, mesh blocks not run; then
                              # everything jointly (0 = joint from the first step; needs model.seg_classes >= 2)
  mesh_every: 1               # run the mesh blocks and their loss terms every N-th step; the N-1 steps between train
                              # the encoder and 8-class head on seg_weight x the head's loss alone (cheaper steps)
  find_unused_parameters: true  # DistributedDataParallel option (deep-supervision heads may go unused)
