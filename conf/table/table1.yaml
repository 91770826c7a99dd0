# @package _global_
# Table 1: ours (update + top-k) at r = 256 / 512 against PCA and Jet at 18 / 112 / 450 neighbours,
# DeepFit, and (not in the paper) the other learned families as their authors released them,
# measured on ablate's data, budget and evaluation, each tested against DeepFit and the paper's
# method (Ours 256; `tested_against`: significance rows beyond the baseline's): PCPNet (ball
# patches, +experiment=pcpnet), Lenssen et al.'s graph network (+experiment=lenssen) and AdaFit
# (single scale, +experiment=adafit). The DeepFit variants that borrow one idea of each family are
# Table 8's. The paper's numbers for the other methods are the `references` (reported, other code,
# data and budgets); HoughCNN and Nesti-Net stay reported only (reports/notes.md says why).
# A column: its label, the overrides that define its run (`python -m ablate OVERRIDES`), optionally
# the label of the column it is tested against (`baseline`), further ones (`tested_against`) and the paper's RMSE (`paper`: the six
# splits, then the Average). `references`: the paper's columns that have no run of ours.
table:
  title: "Table 1: comparison with classic estimators"
  seeds: [0, 1, 2, 3, 4]
  columns:
    - {label: Ours 256, overrides: [+experiment=full, points_per_patch=256, k=50],
       paper: [5.33, 9.21, 16.95, 23.19, 6.16, 6.28, 11.18]}
    - {label: Ours 512, overrides: [+experiment=full, points_per_patch=512, k=100],
       paper: [5.90, 9.10, 16.50, 22.08, 6.40, 6.79, 11.13]}
    - {label: PCA small, overrides: [+experiment=pca, neighbors=18],
       paper: [8.31, 12.00, 40.36, 52.63, 9.14, 9.42, 21.97]}
    - {label: PCA med, overrides: [+experiment=pca, neighbors=112],
       paper: [12.29, 12.87, 18.38, 27.50, 12.81, 13.66, 16.25]}
    - {label: PCA large, overrides: [+experiment=pca, neighbors=450],
       paper: [16.77, 16.87, 18.94, 23.50, 17.26, 19.87, 18.87]}
    - {label: Jet small, overrides: [+experiment=jet, neighbors=18],
       paper: [7.60, 12.36, 41.39, 53.21, 8.49, 8.61, 21.95]}
    - {label: Jet med, overrides: [+experiment=jet, neighbors=112],
       paper: [12.35, 12.84, 18.33, 27.68, 13.13, 13.39, 16.29]}
    - {label: Jet large, overrides: [+experiment=jet, neighbors=450],
       paper: [17.35, 17.42, 18.85, 23.41, 17.80, 19.29, 19.02]}
    - {label: DeepFit 256, overrides: [+experiment=baseline, points_per_patch=256], tested_against: [Ours 256]}
    - {label: PCPNet, overrides: [+experiment=pcpnet], baseline: DeepFit 256, tested_against: [Ours 256]}
    - {label: Lenssen et al., overrides: [+experiment=lenssen], baseline: DeepFit 256, tested_against: [Ours 256]}
    - {label: AdaFit, overrides: [+experiment=adafit], baseline: DeepFit 256, tested_against: [Ours 256]}
  references:
    - {label: HoughCNN, paper: [10.23, 11.62, 22.66, 33.39, 12.47, 11.02, 16.90]}
    - {label: PCPNet ss, paper: [9.68, 11.46, 18.26, 22.80, 13.42, 11.74, 14.56]}
    - {label: PCPNet ms, paper: [9.62, 11.37, 18.37, 23.28, 11.70, 11.16, 14.34]}
    - {label: Nesti-Net, paper: [6.99, 10.11, 17.63, 22.28, 9.00, 8.47, 12.41]}
    - {label: Lenssen, paper: [6.72, 9.95, 17.18, 21.96, 7.73, 7.51, 11.84]}
    - {label: DeepFit, paper: [6.51, 9.21, 16.72, 23.12, 7.31, 7.92, 11.80]}
