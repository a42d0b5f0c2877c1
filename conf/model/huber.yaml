# Huber polynomial with residual-quantile intervals, degree and level chosen by leaving one
# degradation level out (hexfdi/diagnosers/quantifiers.py).
# Selected with model=huber (the train and monitor stages fit and decide with it; hexfdi/train.py).
defaults:
  - base_model
  - _self_
name: huber
params:
  degrees: [1, 2, 3]
  level: [0.05, 0.02, 0.01, 0.005, 0.002]
  target_coverage: 0.99
