# `ablate train --help` (Hydra's help template; Hydra's own options: ablate --hydra-help).
app_name: ablate
header: |-
  ablate: reproduce, ablate and extend learned normal estimation for point clouds
  (DeepFit weights + dynamic top-k selection + point-wise update + n-jet fit).
footer: |-
  Examples:
    ablate +experiment=full                       the paper's method on the built-in benchmark
    ablate +experiment=topk k=50 data=meshes      DeepFit + top-k on the mesh benchmark
    ablate -m +table=table3 data=meshes           sweep a table's runs (conf/table/table3.yaml)
    ablate +experiment=deepfit_release            DeepFit as its released code trains it
    ablate +trainer.strategy=ddp trainer.devices=2   one run on two devices (README: several devices)
    ablate report                                 tables from the run folders under runs/
    ablate runs                                   the run folders under runs/, one line each
  Tab completion: eval "$$(ablate -sc install=bash)". Hydra's own options: ablate --hydra-help.
  Run folders: runs/<data>/<budget>/<experiment>/<readable>-<identity>/ (README.md, "Run folders").
template: |-
  ${hydra.help.header}

  Usage: ablate [train] [group=option ...] [key=value ...]   (same as python -m ablate; the other
  subcommands: ablate --help)

  == Config groups (group=option; +experiment=NAME, and +table=NAME with -m only) ==
  $APP_CONFIG_GROUPS

  == The composed config: override any key (key=value) ==
  $CONFIG

  ${hydra.help.footer}
