# @package _global_
# Table 4 (not in the paper): the jet order, 1 (a plane) to 4, for DeepFit and the full method at
# r = 256, each tested against its order 3 (the paper's). Columns as in table1.yaml.
table:
  title: "Table 4: jet order (r=256; full method: update + top-k, k=50)"
  seeds: [0, 1]
  columns:
    - {label: DeepFit n=1, overrides: [+experiment=baseline, jet_order=1], baseline: DeepFit n=3}
    - {label: DeepFit n=2, overrides: [+experiment=baseline, jet_order=2], baseline: DeepFit n=3}
    - {label: DeepFit n=3, overrides: [+experiment=baseline, jet_order=3]}
    - {label: DeepFit n=4, overrides: [+experiment=baseline, jet_order=4], baseline: DeepFit n=3}
    - {label: Full n=1, overrides: [+experiment=full, jet_order=1], baseline: Full n=3}
    - {label: Full n=2, overrides: [+experiment=full, jet_order=2], baseline: Full n=3}
    - {label: Full n=3, overrides: [+experiment=full, jet_order=3]}
    - {label: Full n=4, overrides: [+experiment=full, jet_order=4], baseline: Full n=3}
