# `ablate predict run=RUN_DIR input=FILE output=FILE` (also python -m ablate.pipeline.predict): a normal
# for every point of any cloud, from a trained run folder or, with no run, a classic method.
run: null          # a complete run folder (its resolved_config.yaml and checkpoints/last.ckpt)
trust: []         # with run=: modules besides ablate's whose classes its config may build (e.g. [my_heads])
input: ???         # .xyz .pts .ply .npy .npz .las .laz (ablate/data/clouds.py)
output: ???        # .normals (PCPNet), .ply (x y z nx ny nz) or .npy, by extension
overwrite: false   # replace an existing output file of normals (never a cloud, a mesh or another array)
method: null       # with no run: pca or jet
neighbors: 18      # classic methods: neighbours besides the point (CGAL's k)
jet_order: 2       # classic jet: the n-jet order
chunk: 64          # patches per batch: memory stays the same whatever the cloud's size
precision: 32      # a run's networks: 32 (float32) or bf16 (bfloat16 autocast; the geometry stays float32/64)
orient: false      # orient the normals consistently (CGAL's minimum-spanning-tree orientation; pip install cgal)
orient_neighbors: 18  # the k-NN graph the orientation propagates over
defaults:
  - override hydra/job_logging: stdout
  - override hydra/hydra_logging: disabled
  - override hydra/help: predict     # ablate predict --help (conf/hydra/help/predict.yaml)
  - _self_
hydra:
  run:
    dir: .
  output_subdir: null
