# Built-in benchmark: procedural shapes made in code (ablate/data/shapes.py), built on first use.
name: procedural
kind: procedural
root: ${cache_dir:}/benchmarks/procedural
n_points: 20000          # points per cloud (PCPNet: 100,000); small so a default run is quick
n_eval: 1000             # evaluation indices per cloud (.pidx; PCPNet: 5,000)
seed: 3627473            # the generator is reset to this before each cloud
progress: true           # tqdm bar over clouds while building
train: [box, lshape, hex_prism, tetrahedron, torus, wavy_sheet]
test: [octahedron, icosahedron, staircase, capped_cylinder, ellipsoid, bumpy_sphere, ring_torus, saddle_sheet]
analytic: [sphere_analytic, cylinder_analytic, sheet_analytic]
validation: [icosahedron, bumpy_sphere]   # their clean + noisy clouds form validationset_whitenoise.txt
