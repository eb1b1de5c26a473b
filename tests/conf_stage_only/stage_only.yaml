# Test-only primary config: the stage group as conf/train.yaml selects it (defaults: stage: s1),
# composed from the real conf/ through a search path the test adds (hydra.searchpath=...).
defaults:
  - stage: s1
  - _self_
