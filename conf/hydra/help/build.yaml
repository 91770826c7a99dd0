# `ablate build --help` (Hydra's help template; Hydra's own options: ablate build --hydra-help).
app_name: ablate build
header: |-
  ablate build: build a benchmark folder (data=procedural: shapes made in code; data=meshes: from a
  folder of meshes), or check one (data=pcpnet), and say where it is. A run builds its benchmark
  on first use too: this builds it ahead, e.g. once before a parallel sweep.
footer: |-
  Examples:
    ablate build                                  the built-in procedural benchmark
    ablate build data=meshes data.mesh_dir=../shared/data/meshes data.root=.cache/benchmarks/meshes
    ablate build data=pcpnet data.root=../shared/data/pcpnet    check a PCPNet folder
  README.md: "Data".
template: |-
  ${hydra.help.header}

  Usage: ablate build [data=procedural|meshes|pcpnet] [data.KEY=VALUE ...]

  == The benchmark's settings (data.KEY=VALUE), as data= composes them ==
  $CONFIG
  ${hydra.help.footer}
