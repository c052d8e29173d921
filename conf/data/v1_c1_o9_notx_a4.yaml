# V1 C1-O9-notX A4: only the acted-on object is visible.
defaults:
  - common@_here_: study
  - colours@condition: c1_o9_notx
  - actions@condition: a4
  - _self_

condition:
  name: v1_c1_o9_notx_a4
  visible_objects: 1
