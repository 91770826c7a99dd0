# DeepFit/PCPNet PointNet. width scales every hidden layer (budget: backbone.width=0.25).
_target_: ablate.model.backbone.PointNetBackbone
width: 1.0
point_transform: true   # quaternion spatial transformer
feature_transform: true # 64x64 feature transformer
