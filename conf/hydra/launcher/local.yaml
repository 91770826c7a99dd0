# The SLURM launcher's code path on this machine: hydra/launcher=local (submitit)
# (pip install "ablate[launchers]"). The keys are hydra-submitit-launcher's (LocalQueueConf).
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 60
cpus_per_task: null
gpus_per_node: null
tasks_per_node: 1
mem_gb: null
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
