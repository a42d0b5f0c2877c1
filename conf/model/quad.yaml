# Polynomial quantifier in x, degree chosen per rotor by leaving one degradation level out
# (hexfdi/diagnosers/quantifiers.py).
# Selected with model=quad (the train and monitor stages fit and decide with it; hexfdi/train.py).
defaults:
  - base_model
  - _self_
name: quad
params:
  degrees: [1, 2, 3]
