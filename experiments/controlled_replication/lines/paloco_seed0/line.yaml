variant: paloco
seed: 0
preset: cpu
