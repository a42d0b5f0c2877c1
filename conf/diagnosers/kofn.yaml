# k-of-n persistence on the paper's probabilities (hexfdi/diagnosers/sequential.py); (k, n)
# chosen on the validation scenarios.
# Read by hexfdi.diagnosers.method_config (python -m hexfdi.report.diagnosers). Selecting it as
# `model=<name>` in a stage needs stage dispatch (not yet: the stages run the paper's method).
name: kofn
params:
  n: [2, 3, 4]
