# V1 C6-O9-notX A2: only the acted-on object is visible.
defaults:
  - common@_here_: study
  - colours@condition: c6_o9_notx
  - actions@condition: a2
  - _self_

condition:
  name: v1_c6_o9_notx_a2
  visible_objects: 1
