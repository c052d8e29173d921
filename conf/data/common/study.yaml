# Shared by every study condition: the factory, the study's test interactions and the seed.
# Held-out interactions are never in a training or validation set; the constant ones (their
# opposite pushes) are in every training set. Both decide the four shared test sets.
seed: 0
condition:
  _target_: mmlang.data.conditions.Condition
  held_out:
    - [pushed left, yellow, banana]
    - [pushed left, white, football]
    - [pushed right, brown, bottle]
    - [pushed right, red, ring]
  constant:
    - [pushed right, yellow, banana]
    - [pushed right, white, football]
    - [pushed left, brown, bottle]
    - [pushed left, red, ring]
