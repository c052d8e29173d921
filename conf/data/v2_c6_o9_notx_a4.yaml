# V2 C6-O9-notX A4: the acted-on object plus one distractor.
defaults:
  - common@_here_: study
  - colours@condition: c6_o9_notx
  - actions@condition: a4
  - _self_

condition:
  name: v2_c6_o9_notx_a4
  visible_objects: 2
