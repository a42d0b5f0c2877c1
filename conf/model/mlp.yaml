# One-hidden-layer torch MLP, width and weight decay chosen on the validation scenarios
# (hexfdi/diagnosers/mlp.py).
# Selected with model=mlp (the train and monitor stages fit and decide with it; hexfdi/train.py).
defaults:
  - base_model
  - _self_
name: mlp
params:
  hidden: [8, 16, 32]
  weight_decay: [0.0001, 0.001]
