# statsmodels MNLogit, L1 weight chosen on the validation scenarios (hexfdi/diagnosers/mnlogit.py).
# Read by hexfdi.diagnosers.method_config (python -m hexfdi.report.diagnosers). Selecting it as
# `model=<name>` in a stage needs stage dispatch (not yet: the stages run the paper's method).
name: mnlogit
params:
  alpha: [0.003, 0.03, 0.3]
