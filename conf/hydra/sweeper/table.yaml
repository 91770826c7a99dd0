# ablate's sweeper (the default, conf/config.yaml). With +table=NAME: every column of
# conf/table/NAME.yaml at every seed of its `table.seeds`, crossed with any sweep on the command
# line; without, Hydra's basic sweep. Exit status 1 if a run did not finish
# (src/hydra_plugins/ablate_table_sweeper/).
_target_: hydra_plugins.ablate_table_sweeper.table_sweeper.TableSweeper
max_batch_size: null
# A seed-rule table (table.seeds: {min, max, until}) reads the runs this results.csv records
# instead of training them again (e.g. hydra.sweeper.known_results=reports/results.csv).
known_results: null
