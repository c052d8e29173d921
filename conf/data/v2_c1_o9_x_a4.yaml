# V2 C1-O9-X A4: the acted-on object plus one distractor.
defaults:
  - common@_here_: study
  - colours@condition: c1_o9_x
  - actions@condition: a4
  - _self_

condition:
  name: v2_c1_o9_x_a4
  visible_objects: 2
