# Polynomial quantifier in x, degree chosen per rotor on the validation scenarios
# (hexfdi/diagnosers/quantifiers.py).
# Read by hexfdi.diagnosers.method_config (python -m hexfdi.report.diagnosers). Selecting it as
# `model=<name>` in a stage needs stage dispatch (not yet: the stages run the paper's method).
name: quad
params:
  degrees: [1, 2, 3]
