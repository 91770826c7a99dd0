# The claims that the README makes about the main job on the built-in default: trained and tested
# on the procedural benchmark (data=procedural, budget=cpu), the paper's method against DeepFit
# (ablate.report.claims; see ../claims.yaml).
claims:
  - {id: d-full-256, says: "the main job (update + top-k) trails DeepFit on the procedural default", table: table3,
     column: 256 +update+top-k, against: 256 baseline, expect: worse}
  - {id: d-full-256-clean, says: "the main job trails DeepFit on the clean procedural shapes", table: table3,
     column: 256 +update+top-k, against: 256 baseline, row: "None", expect: worse}
  - {id: d-full-256-med-noise, says: "the main job trails DeepFit under medium noise", table: table3,
     column: 256 +update+top-k, against: 256 baseline, row: "0.006", expect: worse}
  - {id: d-full-256-high-noise, says: "the main job trails DeepFit under high noise", table: table3,
     column: 256 +update+top-k, against: 256 baseline, row: "0.012", expect: worse}
