# C6-O9-notX: all nine objects, each in all six colours.
colours:
  apple: &all [red, green, blue, yellow, white, brown]
  banana: *all
  cup: *all
  football: *all
  book: *all
  pylon: *all
  bottle: *all
  star: *all
  ring: *all
