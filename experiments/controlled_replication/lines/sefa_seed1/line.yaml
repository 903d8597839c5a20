variant: sefa
seed: 1
preset: cpu
