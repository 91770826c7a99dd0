"""The test splits of the PCPNet benchmark: their stored names, test lists and the paper's labels."""

# Each split's stored name and its test list file, in the paper's row order.
TEST_LISTS: dict[str, str] = {
    "None": "testset_no_noise.txt",
    "0.00125": "testset_low_noise.txt",
    "0.006": "testset_med_noise.txt",
    "0.012": "testset_high_noise.txt",
    "Gradient": "testset_vardensity_gradient.txt",
    "Stripes": "testset_vardensity_striped.txt",
}
SPLITS: tuple[str, ...] = tuple(TEST_LISTS)
# How the paper labels the splits (its table rows); the keys above are the stored names.
SPLIT_LABELS: dict[str, str] = {
    "None": "No noise", "0.00125": "Low noise (σ=0.00125)", "0.006": "Med noise (σ=0.006)",
    "0.012": "High noise (σ=0.012)", "Gradient": "Gradient", "Stripes": "Stripes",
}
