variant: paloco
seed: 1
preset: cpu
