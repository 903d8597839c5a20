variant: robust
seed: 0
preset: cpu
