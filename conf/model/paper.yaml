# The paper's diagnoser (hexfdi/diagnosers/paper.py): perceptron (6 -> 4 softmax) and per-rotor
# Scheffé regressions (mission.md §3). The default (conf/model/default.yaml aliases it).
# name and params keep the schema's defaults (paper, {}), so this file composes as before.
defaults:
  - base_model
  - _self_
