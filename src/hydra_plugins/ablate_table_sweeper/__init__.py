"""ablate's table sweeper, a Hydra sweeper plugin (Hydra loads plugins from ``hydra_plugins``)."""
