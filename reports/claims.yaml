# The claims that the README and reports/notes.md make about the mesh benchmark's tables, each with
# the columns it rests on (ablate.report.claims). `ablate report` checks each against the tables it
# builds and writes claims.md / claims.csv beside them: the README and the notes say only what
# claims.md supports, and quote its figures (tests/report/test_claims.py checks the README's).
claims:
  # Table 3: the paper's ablation
  - {id: t3-update-256, says: "the update beats DeepFit at r = 256", table: table3, column: 256 +update, against: 256 baseline}
  - {id: t3-topk-256, says: "top-k beats DeepFit at r = 256", table: table3, column: 256 +top-k, against: 256 baseline}
  - {id: t3-full-256, says: "update + top-k beats DeepFit at r = 256", table: table3, column: 256 +update+top-k, against: 256 baseline}
  - {id: t3-update-512, says: "the update beats DeepFit at r = 512", table: table3, column: 512 +update, against: 512 baseline}
  - {id: t3-topk-512, says: "top-k beats DeepFit at r = 512", table: table3, column: 512 +top-k, against: 512 baseline}
  - {id: t3-full-512, says: "update + top-k beats DeepFit at r = 512", table: table3, column: 512 +update+top-k, against: 512 baseline}
  - {id: t3-full-vs-topk-256, says: "update + top-k beats top-k alone at r = 256 (the paper's ordering)", table: table3,
     column: 256 +update+top-k, against: 256 +top-k}
  - {id: t3-full-vs-topk-512, says: "update + top-k beats top-k alone at r = 512", table: table3,
     column: 512 +update+top-k, against: 512 +top-k}
  - {id: t3-512-trails-256, says: "DeepFit at r = 512 trails r = 256 at budget=cpu", table: table3,
     column: 512 baseline, against: 256 baseline, expect: worse}
  # Table 1: the paper's method against DeepFit and the classic methods
  - {id: t1-ours-vs-deepfit, says: "the paper's method beats DeepFit", table: table1, column: Ours 256, against: DeepFit 256}
  - {id: t1-ours-vs-pca, says: "the paper's method beats the best classic column (PCA, 112 neighbours)", table: table1,
     column: Ours 256, against: PCA med}
  # Table 8: DeepFit variants that borrow one idea of each other family, alone and with the paper's two ideas
  - {id: t8-ours-vs-iterative, says: "the paper's method beats DeepFit + re-weighted plane", table: table8,
     column: +update+top-k, against: +re-weighted plane}
  - {id: t8-ours-vs-offsets, says: "the paper's method beats DeepFit + direct offsets", table: table8,
     column: +update+top-k, against: +offsets}
  - {id: t8-ours-vs-regression, says: "the paper's method beats DeepFit + regressed normal", table: table8,
     column: +update+top-k, against: +regressed normal}
  - {id: t8-iterative-vs-deepfit, says: "DeepFit + re-weighted plane beats DeepFit", table: table8,
     column: +re-weighted plane, against: DeepFit}
  - {id: t8-regression-vs-deepfit, says: "DeepFit + regressed normal trails DeepFit", table: table8,
     column: +regressed normal, against: DeepFit, expect: worse}
  - {id: t8-plane-vs-jet, says: "DeepFit with a plane (jet order 1) beats DeepFit's jet (order 3)", table: table8,
     column: "DeepFit, jet order 1", against: DeepFit}
  - {id: t8-iterative-vs-plane, says: "the re-weighted plane beats DeepFit's weighted plane (jet order 1)", table: table8,
     column: +re-weighted plane, against: "DeepFit, jet order 1"}
  - {id: t8-topk-on-iterative, says: "top-k helps the re-weighted plane too", table: table8, column: +re-weighted plane+top-k,
     against: +re-weighted plane}
  - {id: t8-offsets-vs-update, says: "direct offsets beat the paper's update", table: table8, column: +offsets, against: +update}
  - {id: t8-offsets-topk-vs-full, says: "direct offsets + top-k beat the paper's update + top-k", table: table8,
     column: +offsets+top-k, against: +update+top-k}
  # Table 5: one component at a time
  - {id: t5-uniform, says: "uniform weights trail DeepFit's learned weights", table: table5, column: uniform weights,
     against: DeepFit, expect: worse}
  - {id: t5-topk-in-training, says: "top-k must be trained with, not only applied at test (the paper's Fig. 4)", table: table5,
     column: top-k train+test, against: top-k test only}
  # Table 6: ablate's baseline against DeepFit's release
  - {id: t6-release, says: "the release's training trails ablate's baseline at budget=cpu", table: table6, column: release,
     against: ablate, expect: worse}
  - {id: t6-full-on-zero-init-release, says: "the full method gains on the release once its transformers start at the identity",
     table: table6, column: full on release zero-init STN, against: release zero-init STN}
  # Table 7: the gains as training grows
  - {id: t7-update-x1, says: "the update beats DeepFit at x1", table: table7, column: 256 +update x1, against: 256 baseline x1}
  - {id: t7-update-x4, says: "the update beats DeepFit at x4", table: table7, column: 256 +update x4, against: 256 baseline x4}
  - {id: t7-update-x16, says: "the update beats DeepFit at x16", table: table7, column: 256 +update x16, against: 256 baseline x16}
  - {id: t7-topk-x4, says: "top-k beats DeepFit at x4", table: table7, column: 256 +top-k x4, against: 256 baseline x4}
  - {id: t7-topk-x16, says: "top-k beats DeepFit at x16", table: table7, column: 256 +top-k x16, against: 256 baseline x16}
  - {id: t7-full-x4, says: "update + top-k beats DeepFit at x4", table: table7, column: 256 +update+top-k x4, against: 256 baseline x4}
  - {id: t7-full-x16, says: "update + top-k beats DeepFit at x16", table: table7, column: 256 +update+top-k x16,
     against: 256 baseline x16}
  - {id: t7-update-grows, says: "the update's gain grows from x1 to x4", table: table7, column: 256 +update x4,
     against: 256 baseline x4, than: [256 +update x1, 256 baseline x1]}
  - {id: t7-topk-grows, says: "top-k's gain grows from x1 to x4", table: table7, column: 256 +top-k x4,
     against: 256 baseline x4, than: [256 +top-k x1, 256 baseline x1]}
  - {id: t7-full-grows, says: "update + top-k's gain grows from x1 to x4", table: table7, column: 256 +update+top-k x4,
     against: 256 baseline x4, than: [256 +update+top-k x1, 256 baseline x1]}
  - {id: t7-full-vs-topk-x1, says: "update + top-k beats top-k alone at x1", table: table7, column: 256 +update+top-k x1,
     against: 256 +top-k x1}
  - {id: t7-full-vs-topk-x4, says: "update + top-k beats top-k alone at x4", table: table7, column: 256 +update+top-k x4,
     against: 256 +top-k x4}
  - {id: t7-full-vs-topk-x16, says: "update + top-k beats top-k alone at x16", table: table7, column: 256 +update+top-k x16,
     against: 256 +top-k x16}
  - {id: t7-update-512-x4, says: "the update beats DeepFit at r = 512, x4", table: table7, column: 512 +update x4,
     against: 512 baseline x4}
  - {id: t7-512-trails-256-x4, says: "DeepFit at r = 512 still trails r = 256 at x4", table: table7, column: 512 baseline x4,
     against: 256 baseline x4, expect: worse}
  - {id: t6-paper-text, says: "the paper's text as printed trains worse than ablate's baseline at budget=cpu", table: table6,
     column: paper text, against: ablate, expect: worse}
