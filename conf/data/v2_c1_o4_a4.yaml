# V2 C1-O4 A4: the acted-on object plus one distractor.
defaults:
  - common@_here_: study
  - colours@condition: c1_o4
  - actions@condition: a4
  - _self_

condition:
  name: v2_c1_o4_a4
  visible_objects: 2
