# @package _global_
# Table 6 (not in the paper): ablate's DeepFit baseline against DeepFit's released training
# (+experiment=deepfit_release), each difference of the release switched alone on ablate's
# baseline, the full method (update + top-k, k = 50) on top of both, and the release with
# ablate's zero-initialised transformers, alone and under the full method, the paper's text
# (+experiment=paper_text) and the release started as DeepFit starts its weight head
# (+experiment=deepfit_release_init), each alone and under the full method, at r = 256. README:
# "Differences from DeepFit's release". Columns as in table1.yaml.
table:
  title: "Table 6: ablate's baseline against DeepFit's release, one difference at a time (r=256)"
  seeds: [0, 1]
  columns:
    - {label: ablate, overrides: [+experiment=baseline]}
    - {label: release, overrides: [+experiment=deepfit_release], baseline: ablate}
    - {label: own normals, overrides: [+experiment=baseline, loss.neighbor_target=own], baseline: ablate}
    - {label: release regulariser, overrides: [+experiment=baseline, loss.transform_form=elementwise,
       loss.point_transform=0.1], baseline: ablate}
    - {label: "0.5 sin", overrides: [+experiment=baseline, loss.center=0.5], baseline: ablate}
    - {label: weight decay, overrides: [+experiment=baseline, optimizer.weight_decay=1.0e-7], baseline: ablate}
    - {label: STN init, overrides: [+experiment=baseline, backbone.stn_init=default], baseline: ablate}
    - {label: "fallback >18", overrides: [+experiment=baseline, fit.fallback_count=19], baseline: ablate}
    - {label: pooled draws, overrides: [+experiment=baseline, datamodule.draws=pooled], baseline: ablate}
    - {label: full on ablate, overrides: [+experiment=full, k=50], baseline: ablate}
    - {label: full on release, overrides: [+experiment=deepfit_release, selection=topk, update=pointwise, k=50],
       baseline: release}
    - {label: release zero-init STN, overrides: [+experiment=deepfit_release, backbone.stn_init=zero], baseline: ablate}
    - {label: full on release zero-init STN, overrides: [+experiment=deepfit_release, backbone.stn_init=zero,
       selection=topk, update=pointwise, k=50], baseline: release zero-init STN}
    - {label: paper text, overrides: [+experiment=paper_text], baseline: ablate}
    - {label: full on paper text, overrides: [+experiment=paper_text, selection=topk, update=pointwise, k=50],
       baseline: paper text}
    - {label: release DeepFit init, overrides: [+experiment=deepfit_release_init], baseline: release}
    - {label: full on release DeepFit init, overrides: [+experiment=deepfit_release_init, selection=topk,
       update=pointwise, k=50], baseline: release DeepFit init}
