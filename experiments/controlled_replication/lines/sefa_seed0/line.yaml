variant: sefa
seed: 0
preset: cpu
