# The built-in procedural benchmark at PCPNet's density: 100,000 points a cloud and 5,000
# evaluation indices, as PCPNet's clouds have. A 256-point patch then covers about 0.45 times the
# radius it covers at the default 20,000 points; building it took 3.6 times as long and takes five
# times the disk (README: "What it shows there").
defaults:
  - procedural
  - _self_
name: procedural_100k
root: ${cache_dir:}/benchmarks/procedural_100k
n_points: 100000
n_eval: 5000
