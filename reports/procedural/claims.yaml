# The claims that the README and reports/notes.md make about the runs trained on the mesh benchmark
# and tested on the procedural benchmark's shapes (ablate.report.claims; see ../claims.yaml).
claims:
  - {id: p3-update-256, says: "the update's gain survives on shapes training never saw (r = 256, x1)", table: table3,
     column: 256 +update, against: 256 baseline}
  - {id: p3-topk-256, says: "top-k's gain survives on shapes training never saw (r = 256)", table: table3,
     column: 256 +top-k, against: 256 baseline}
  - {id: p3-full-256, says: "update + top-k's gain survives on shapes training never saw (r = 256)", table: table3,
     column: 256 +update+top-k, against: 256 baseline}
  - {id: p3-topk-256-clean, says: "top-k gains on the clean procedural shapes", table: table3, column: 256 +top-k,
     against: 256 baseline, row: "None"}
  - {id: p3-topk-256-high-noise, says: "top-k loses under high noise on procedural shapes", table: table3,
     column: 256 +top-k, against: 256 baseline, row: "0.012", expect: worse}
  - {id: p3-topk-512, says: "top-k's gain survives on procedural shapes at r = 512", table: table3, column: 512 +top-k,
     against: 512 baseline}
  - {id: p7-update-x4, says: "the update's gain survives on procedural shapes at x4", table: table7,
     column: 256 +update x4, against: 256 baseline x4}
  - {id: p7-update-x16, says: "the update's gain survives on procedural shapes at x16", table: table7,
     column: 256 +update x16, against: 256 baseline x16}
  - {id: p7-update-fades, says: "the update's gain on procedural shapes shrinks from x1 to x4", table: table7,
     column: 256 +update x1, against: 256 baseline x1, than: [256 +update x4, 256 baseline x4]}
  - {id: p7-full-x16, says: "update + top-k loses to DeepFit on procedural shapes at x16", table: table7,
     column: 256 +update+top-k x16, against: 256 baseline x16, expect: worse}
