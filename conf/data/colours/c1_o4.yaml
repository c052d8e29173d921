# C1-O4: the four test objects, one colour each (exclusive by construction).
colours:
  banana: [yellow]
  football: [white]
  bottle: [brown]
  ring: [red]
