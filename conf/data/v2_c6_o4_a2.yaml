# V2 C6-O4 A2: the acted-on object plus one distractor.
defaults:
  - common@_here_: study
  - colours@condition: c6_o4
  - actions@condition: a2
  - _self_

condition:
  name: v2_c6_o4_a2
  visible_objects: 2
