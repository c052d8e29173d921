# V1 C6-O4 A4: only the acted-on object is visible.
defaults:
  - common@_here_: study
  - colours@condition: c6_o4
  - actions@condition: a4
  - _self_

condition:
  name: v1_c6_o4_a4
  visible_objects: 1
