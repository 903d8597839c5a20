"""The batched MuJoCo training env: the Go1 worlds (go1_env), their model (model), terrain, randomization,
perturbations, rewards, curricula, gait bookkeeping and observations, each in its own module, and the env's
config (config)."""
