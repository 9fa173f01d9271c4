# TransGraspNet-Det, CPU "lite" preset, RGB-D input variant (issue #13): configs/det_lite.yaml with model.input_channels
# rgbd = RGB + 3 channels from the raw sensor depth (scaled depth, validity, height above the RANSAC bench plane).
# Start it from the RGB detector: --init <RGB run or weights dir> copies every weight and widens the stem conv with
# zero weights for the depth channels, so step 0 predicts exactly what the RGB detector does. Needs RGB-D data.
# As with det_lite.yaml, switch the Table I variant by layering configs/det_variant_<baseline|attention|edge|full>.yaml on top.
model:
  num_classes: 2            # background + transparent object
  input_channels: rgbd      # rgb = the paper's detector (default); rgbd needs raw depth + intrinsics in training and at inference
  min_size: 320             # 640x480 frames run at 427x320
  max_size: 480
  backbone: {depth: 18, returned_layers: [1, 2, 3], fpn_channels: 96, trainable_layers: 5, norm: auto}
  attention: {enabled: true, reduction: 16, kernel_size: 7}
  edge: {enabled: true, channels: 32, num_convs: 2, loss_weight: 1.0, dice_eps: 1.0}
  anchor_sizes: [16, 40, 96, 192]     # levels at strides 4, 8, 16 and the pooled 32
  aspect_ratios: [0.5, 1.0, 2.0]
  rpn_pre_nms_top_n_train: 1000
  rpn_pre_nms_top_n_test: 300
  rpn_post_nms_top_n_train: 500
  rpn_post_nms_top_n_test: 100
  rpn_batch_size_per_image: 256
  box_batch_size_per_image: 128
  box_representation_size: 256
  box_detections_per_img: 20
  mask_layers: [96, 96]
  score_threshold: 0.5
  mask_threshold: 0.5
data:
  label_mode: transparent
  val_fraction: 0.1
  eval_max_images: 50
  augment: {hflip_prob: 0.5, scale_range: [0.75, 1.25], brightness: 0.2, contrast: 0.2, saturation: 0.2}
train:
  epochs: 30
  batch_size: 4
  grad_clip_norm: 10.0
  checkpoint_every_steps: 100
  eval_every_steps: 0
  optim: {name: sgd, lr: 0.01, momentum: 0.9, weight_decay: 0.0001}
  schedule: {name: cosine, warmup_steps: 200, warmup_factor: 0.001}
