# A4: all four scripted actions.
actions: [pushed left, pushed right, picked up, put down]
