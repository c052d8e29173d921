# C6-O4: the four test objects, each in all six colours.
colours:
  banana: &all [red, green, blue, yellow, white, brown]
  football: *all
  bottle: *all
  ring: *all
