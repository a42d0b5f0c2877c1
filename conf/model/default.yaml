# Alias of model=paper (conf/model/paper.yaml), kept so that existing `model=default`
# overrides and the default study compose exactly as before.
defaults:
  - paper
  - _self_
