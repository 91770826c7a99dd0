"""The paper's reported RMSE numbers (degrees), typed from ../shared/paper/NOTES.md.

These are the only place the paper's numbers live. They are shown as separate, labelled
reference columns after our columns and never take part in bolding or in our cells. Each
column lists the six splits in ``collect.SPLITS`` order followed by the paper's Average (as
printed: the paper's rounding means it can differ from the mean of the six by 0.01).
"""

from __future__ import annotations

PREFIX = "paper: "

# Table 1: ours, the classic baselines, then the learned methods the paper compares with.
TABLE1 = {
    "Ours 256": (5.33, 9.21, 16.95, 23.19, 6.16, 6.28, 11.18),
    "Ours 512": (5.90, 9.10, 16.50, 22.08, 6.40, 6.79, 11.13),
    "PCA small": (8.31, 12.00, 40.36, 52.63, 9.14, 9.42, 21.97),
    "PCA med": (12.29, 12.87, 18.38, 27.50, 12.81, 13.66, 16.25),
    "PCA large": (16.77, 16.87, 18.94, 23.50, 17.26, 19.87, 18.87),
    "Jet small": (7.60, 12.36, 41.39, 53.21, 8.49, 8.61, 21.95),
    "Jet med": (12.35, 12.84, 18.33, 27.68, 13.13, 13.39, 16.29),
    "Jet large": (17.35, 17.42, 18.85, 23.41, 17.80, 19.29, 19.02),
    "HoughCNN": (10.23, 11.62, 22.66, 33.39, 12.47, 11.02, 16.90),
    "PCPNet ss": (9.68, 11.46, 18.26, 22.80, 13.42, 11.74, 14.56),
    "PCPNet ms": (9.62, 11.37, 18.37, 23.28, 11.70, 11.16, 14.34),
    "Nesti-Net": (6.99, 10.11, 17.63, 22.28, 9.00, 8.47, 12.41),
    "Lenssen": (6.72, 9.95, 17.18, 21.96, 7.73, 7.51, 11.84),
    "DeepFit": (6.51, 9.21, 16.72, 23.12, 7.31, 7.92, 11.80),
}

# Table 2: top-k; k = r is the baseline without selection.
TABLE2 = {
    "r=256 k=30": (6.45, 9.63, 16.91, 22.63, 6.76, 7.24, 11.60),
    "r=256 k=50": (5.48, 9.19, 16.87, 23.29, 6.27, 6.38, 11.25),
    "r=256 k=100": (5.73, 9.02, 16.79, 23.08, 6.52, 6.78, 11.32),
    "r=256 k=150": (5.80, 8.98, 16.80, 23.18, 6.58, 6.96, 11.38),
    "r=256 k=256": (6.51, 9.21, 16.72, 23.12, 7.31, 7.92, 11.80),
    "r=512 k=50": (6.19, 9.31, 16.71, 22.30, 6.58, 7.00, 11.35),
    "r=512 k=100": (6.07, 9.18, 16.57, 22.12, 6.45, 6.86, 11.21),
    "r=512 k=150": (6.27, 9.19, 16.51, 22.13, 6.68, 7.00, 11.30),
    "r=512 k=512": (7.19, 9.40, 16.25, 21.77, 7.86, 8.80, 11.88),
}

# Table 3: ablation. Note "256 +update+top-k" Stripes is 6.29 here but 6.28 in Table 1: the
# paper prints both; each table keeps its own.
TABLE3 = {
    "256 baseline": (6.51, 9.21, 16.72, 23.12, 7.31, 7.92, 11.80),
    "256 +update": (5.86, 9.19, 16.73, 22.90, 6.64, 6.94, 11.37),
    "256 +top-k": (5.48, 9.19, 16.87, 23.29, 6.27, 6.38, 11.25),
    "256 +update+top-k": (5.33, 9.21, 16.95, 23.19, 6.16, 6.29, 11.18),
    "512 baseline": (7.19, 9.40, 16.25, 21.77, 7.86, 8.80, 11.88),
    "512 +update": (6.33, 9.31, 16.37, 21.85, 6.76, 7.56, 11.36),
    "512 +top-k": (6.07, 9.18, 16.57, 22.12, 6.45, 6.86, 11.21),
    "512 +update+top-k": (5.90, 9.10, 16.50, 22.08, 6.40, 6.79, 11.13),
}

# The paper's "improv." row of Table 3 (%, Average against the baseline of the same r).
TABLE3_IMPROVEMENT = {
    "256 +update": 3.64, "256 +top-k": 4.66, "256 +update+top-k": 5.25,
    "512 +update": 4.38, "512 +top-k": 5.64, "512 +update+top-k": 6.31,
}

RMSE = {"table1": TABLE1, "table2": TABLE2, "table3": TABLE3}
IMPROVEMENT = {"table3": TABLE3_IMPROVEMENT}
