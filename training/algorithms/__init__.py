"""What rsl_rl's algorithms lack for PA-LOCO: latent distillation (distillation) and the mirror of this env's
observations for rsl_rl's symmetry extension (symmetry)."""
