# k-of-n persistence on the paper's probabilities (hexfdi/diagnosers/sequential.py); (k, n)
# chosen on the validation scenarios.
# Selected with model=kofn (the train and monitor stages fit and decide with it; hexfdi/train.py).
defaults:
  - base_model
  - _self_
name: kofn
params:
  n: [2, 3, 4]
