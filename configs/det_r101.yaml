# TransGraspNet-Det as in the paper: ResNet-101 + FPN(256), E-CBAM and Edge Branch, torchvision Mask R-CNN sizes.
# With --backbone-weights (ImageNet ResNet-101) the norm resolves to frozen BatchNorm; torchvision then trains
# the top 3 stages (add --set model.backbone.trainable_layers=3). From random init all 5 must train.
model:
  num_classes: 2
  min_size: 800
  max_size: 1333
  backbone: {depth: 101, fpn_channels: 256, trainable_layers: 5, norm: auto}
  attention: {enabled: true, reduction: 16, kernel_size: 7}
  edge: {enabled: true, channels: 64, num_convs: 2, loss_weight: 1.0, dice_eps: 1.0}
train:
  epochs: 20
  batch_size: 2
  optim: {name: sgd, lr: 0.002, momentum: 0.9, weight_decay: 0.0001}
  schedule: {name: step, warmup_steps: 500, milestones: [0.67, 0.89], gamma: 0.1}
