# Normalised-strain classifier eps_i/mu_eps (hexfdi/diagnosers/normalised.py); no own
# hyper-parameter: model.perceptron settings as the paper.
# Read by hexfdi.diagnosers.method_config (python -m hexfdi.report.diagnosers). Selecting it as
# `model=<name>` in a stage needs stage dispatch (not yet: the stages run the paper's method).
name: normalised
params: {}
