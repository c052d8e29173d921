# C1-O9-X: the test objects as in C1-O4; the other five objects take one colour each that no
# test object has (green or blue). The green/blue assignment is our choice (not published).
colours:
  apple: [green]
  banana: [yellow]
  cup: [blue]
  football: [white]
  book: [blue]
  star: [green]
  bottle: [brown]
  pylon: [green]
  ring: [red]
