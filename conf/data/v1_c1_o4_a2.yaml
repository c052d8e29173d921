# V1 C1-O4 A2: only the acted-on object is visible.
defaults:
  - common@_here_: study
  - colours@condition: c1_o4
  - actions@condition: a2
  - _self_

condition:
  name: v1_c1_o4_a2
  visible_objects: 1
