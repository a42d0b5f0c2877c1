# CUSUM on the log posterior ratio (hexfdi/diagnosers/sequential.py); h and clip chosen on the
# validation scenarios.
# Selected with model=cusum (the train and monitor stages fit and decide with it; hexfdi/train.py).
defaults:
  - base_model
  - _self_
name: cusum
params:
  h: [1.0, 2.0, 4.0, 8.0, 16.0]
  clip: [5.0, 10.0]
