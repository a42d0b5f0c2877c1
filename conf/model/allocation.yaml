# The paper's perceptron and Scheffé line, the line fitted in the degradation z(x) that the
# hexacopter's steady thrust allocation implies from the normalised strain x, not in x
# (hexfdi/diagnosers/allocation.py: derivation, and the leave-one-level-out check that chose it).
# Selected with model=allocation (the train and monitor stages fit and decide with it).
defaults:
  - base_model
  - _self_
name: allocation
params: {}
