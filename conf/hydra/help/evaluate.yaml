# `ablate evaluate --help` (Hydra's help template; Hydra's own options: ablate evaluate --hydra-help).
app_name: ablate evaluate
header: |-
  ablate evaluate: a trained run, or another method's normals, scored on any benchmark without
  training, into a run folder of its own that the tables select like any run.
footer: |-
  Examples:
    ablate evaluate run=runs/meshes/cpu/full/RUN data=pcpnet data.root=../shared/data/pcpnet
    ablate evaluate run=runs/meshes/cpu/full/RUN data=procedural
    ablate evaluate normals_dir=results/mine label=mine budget_name=cpu data=pcpnet data.root=DIR
  README.md: "A trained run on another benchmark".
template: |-
  ${hydra.help.header}

  Usage: ablate evaluate run=RUN_DIR [data=NAME] [data.KEY=VALUE ...] [key=value ...]
         ablate evaluate normals_dir=DIR label=NAME budget_name=BUDGET [data=NAME] [key=value ...]

  The benchmark: data=pcpnet (the default; data.root=DIR, a PCPNet-layout folder), meshes or
  procedural, then any data.KEY=VALUE (ablate build --help shows them).

  == Settings (key=value) ==
  ${settings_of:evaluate}

  ${hydra.help.footer}
