# The jobs of a table sweep (+table=NAME): every column of conf/table/NAME.yaml at every seed of
# its `table.seeds`, crossed with any sweep on the command line (ablate/sweep.py).
_target_: ablate.sweep.TableSweeper
max_batch_size: null
