"""What rsl_rl's algorithms lack for PA-LOCO: latent distillation (distillation)."""
