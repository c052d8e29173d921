# C1-O9-notX: all nine objects, one colour each; the test objects' colours are shared.
colours:
  apple: [red]
  banana: [yellow]
  cup: [yellow]
  football: [white]
  book: [brown]
  star: [white]
  bottle: [brown]
  pylon: [yellow]
  ring: [red]
