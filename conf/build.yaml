# `ablate build data=meshes data.root=OUT`: build a benchmark folder and say where.
defaults:
  - data: procedural
  - override hydra/help: build     # ablate build --help (conf/hydra/help/build.yaml)
  - override hydra/job_logging: stdout   # nothing written where it is run: the benchmark is its output
  - override hydra/hydra_logging: disabled
  - _self_

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
