# V2 C1-O9-X A2: the acted-on object plus one distractor.
defaults:
  - common@_here_: study
  - colours@condition: c1_o9_x
  - actions@condition: a2
  - _self_

condition:
  name: v2_c1_o9_x_a2
  visible_objects: 2
