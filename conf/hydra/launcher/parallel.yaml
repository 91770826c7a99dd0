# Several runs at once on this machine: hydra/launcher=parallel (joblib; pip install "ablate[launchers]").
# Each run sets its own torch threads (`threads`, default every CPU), so the results equal the basic
# launcher's; with n_jobs runs at once, set threads to CPUs / n_jobs for speed (results then follow
# that thread count). The keys are hydra-joblib-launcher's (JobLibLauncherConf).
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: 2
backend: null
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
