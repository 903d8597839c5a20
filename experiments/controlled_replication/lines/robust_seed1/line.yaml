variant: robust
seed: 1
preset: cpu
