# python -m ablate.build data=meshes data.root=OUT: build a benchmark folder and say where.
defaults:
  - data: procedural
  - _self_

hydra:
  run:
    dir: .cache/hydra/build/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
  job:
    chdir: false
