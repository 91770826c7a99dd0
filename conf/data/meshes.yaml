# PCPNet-protocol benchmark built from real meshes (split of ../shared/data/README.md).
# The meshes are read from mesh_dir (never committed); the clouds are built into root on first use.
name: meshes
kind: meshes
mesh_dir: ../shared/data/meshes
root: ${cache_dir:}/benchmarks/meshes
n_points: 100000
n_eval: 5000
seed: 3627473
progress: true           # tqdm bar over clouds while building
train: [fandisk, couplingdown, anchor, bunny, armadillo, dragon, elephant, cow]
test: [icosahedron, octahedron, star, cube, pipe, rotor, pinion, part, joint, helmet,
       knot, homer, camel, bull, horse, spot, teapot, rocker-arm, nefertiti]
analytic: [sphere_analytic, cylinder_analytic, sheet_analytic]
validation: [star, bull]      # test shapes; their clean + noisy clouds form validationset_whitenoise.txt
