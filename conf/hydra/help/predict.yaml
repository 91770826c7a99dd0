# `ablate predict --help` (Hydra's help template; Hydra's own options: ablate predict --hydra-help).
app_name: ablate predict
header: |-
  ablate predict: a normal for every point of a point cloud, from a trained run's model or, with no
  run, a classic fit (PCA or jet: no training needed).
footer: |-
  Examples:
    ablate predict run=src/ablate/shipped/full-cpu input=src/ablate/shipped/staircase.ply output=runs/staircase_normals.ply
    ablate predict method=jet neighbors=18 jet_order=2 input=cloud.xyz output=cloud.normals
    ablate predict run=RUN_DIR input=scan.laz output=scan_normals.ply orient=true
  A run folder: any complete one `ablate runs` lists. README.md: "Normals for your own cloud".
template: |-
  ${hydra.help.header}

  Usage: ablate predict run=RUN_DIR input=FILE output=FILE [key=value ...]
         ablate predict method=pca|jet input=FILE output=FILE [key=value ...]

  == Settings (key=value) ==
  ${settings_of:predict}

  ${hydra.help.footer}
