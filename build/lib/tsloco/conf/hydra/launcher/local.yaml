# Local parallel sweeps: python -m tsloco.train -m hydra/launcher=local seed=0,1,2,3,4
# Each run uses env.workers threads; keep n_jobs * env.workers <= cores.
defaults:
  - joblib
n_jobs: 2
