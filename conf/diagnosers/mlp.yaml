# One-hidden-layer torch MLP, width and weight decay chosen on the validation scenarios
# (hexfdi/diagnosers/mlp.py).
# Read by hexfdi.diagnosers.method_config (python -m hexfdi.report.diagnosers). Selecting it as
# `model=<name>` in a stage needs stage dispatch (not yet: the stages run the paper's method).
name: mlp
params:
  hidden: [8, 16, 32]
  weight_decay: [0.0001, 0.001]
