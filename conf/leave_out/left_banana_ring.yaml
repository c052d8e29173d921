# A grid-wide leave-out, a dev leave-out (mmlang.data.leave_outs). Held out: the pushes left of
# yellow banana, red ring and the pushes right of the other two test objects; their opposite
# pushes are the constant set. Valid for all 20 conditions, which share its test sets.
name: left_banana_ring
held_out:
  - [pushed left, yellow, banana]
  - [pushed right, white, football]
  - [pushed right, brown, bottle]
  - [pushed left, red, ring]
constant:
  - [pushed right, yellow, banana]
  - [pushed left, white, football]
  - [pushed left, brown, bottle]
  - [pushed right, red, ring]
