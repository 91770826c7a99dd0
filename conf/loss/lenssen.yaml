# Lenssen et al.'s loss (their train script): per fit, mean min(|N - N_gt|, |N + N_gt|), the
# unoriented distance, not squared; every fit's weighs the same. The fits are detached from one
# another (model/lenssen.py), so the sum trains each fit alone. No transforms, so no L_reg.
defaults:
  - sin
  - _self_
form: distance
iterations: 1.0
