# Huber polynomial with residual-quantile intervals (hexfdi/diagnosers/quantifiers.py).
# Read by hexfdi.diagnosers.method_config (python -m hexfdi.report.diagnosers). Selecting it as
# `model=<name>` in a stage needs stage dispatch (not yet: the stages run the paper's method).
name: huber
params:
  degrees: [1, 2, 3]
  level: [0.05, 0.02, 0.01, 0.005, 0.002]
  target_coverage: 0.99
