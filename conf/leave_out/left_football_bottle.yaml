# A grid-wide leave-out, a dev leave-out (mmlang.data.leave_outs). Held out: the pushes left of
# white football, brown bottle and the pushes right of the other two test objects; their opposite
# pushes are the constant set. Valid for all 20 conditions, which share its test sets.
name: left_football_bottle
held_out:
  - [pushed right, yellow, banana]
  - [pushed left, white, football]
  - [pushed left, brown, bottle]
  - [pushed right, red, ring]
constant:
  - [pushed left, yellow, banana]
  - [pushed right, white, football]
  - [pushed right, brown, bottle]
  - [pushed left, red, ring]
