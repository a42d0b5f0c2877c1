# statsmodels MNLogit, L1 weight chosen on the validation scenarios (hexfdi/diagnosers/mnlogit.py).
# Selected with model=mnlogit (the train and monitor stages fit and decide with it; hexfdi/train.py).
defaults:
  - base_model
  - _self_
name: mnlogit
params:
  alpha: [0.003, 0.03, 0.3]
