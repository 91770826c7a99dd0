# DeepFit/PCPNet PointNet. width scales every hidden layer (budget: backbone.width=0.25).
_target_: ablate.model.backbone.PointNetBackbone
width: 1.0
point_transform: true   # quaternion spatial transformer
feature_transform: true # 64x64 feature transformer
stn_init: zero          # both transformers' output layers: zero (exact identity at start) or default
                        # (PyTorch's initialisation, as DeepFit's release)
scales: []              # AdaFit's Cascaded Scale Aggregation: the nearest points each stage keeps
                        # (its release: [350, 175] of 700); [] none. Added later: enters a run's
                        # identity only when set
