# A2: the two pushing actions only.
actions: [pushed left, pushed right]
