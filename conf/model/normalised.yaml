# Normalised-strain classifier eps_i/mu_eps (hexfdi/diagnosers/normalised.py); no own
# hyper-parameter: model.perceptron settings as the paper.
# Selected with model=normalised (the train and monitor stages fit and decide with it; hexfdi/train.py).
defaults:
  - base_model
  - _self_
name: normalised
params: {}
