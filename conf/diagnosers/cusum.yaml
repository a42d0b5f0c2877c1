# CUSUM on the log posterior ratio (hexfdi/diagnosers/sequential.py); h and clip chosen on the
# validation scenarios.
# Read by hexfdi.diagnosers.method_config (python -m hexfdi.report.diagnosers). Selecting it as
# `model=<name>` in a stage needs stage dispatch (not yet: the stages run the paper's method).
name: cusum
params:
  h: [1.0, 2.0, 4.0, 8.0, 16.0]
  clip: [5.0, 10.0]
