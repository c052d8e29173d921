"""Reporting: the tables and figures built from finished runs' results.json, never from a
training process.

- ``repeats``: the statistics of repeated runs (seeds): mean and standard deviation per set and
  language mode (tools/summarize_runs.py), and the Welch test that judges a difference between
  two sets of runs.
- ``study_table``: the study's grid as its table (tools/make_table.py).
- ``architecture_table``: the architecture comparison against the study's LSTM
  (tools/make_table.py --architectures).
- ``findings``: the study's findings judged pair by pair on the grid's table (Welch tests).
- ``report``: what the one-table, one-figure reports share.

The runs are read through ``mmlang.records`` (which runs are repeats of one another, old
records normalized); the commits they were made with (listed under the tables) are
``mmlang.provenance.Commits``. What a run measures is ``mmlang.metrics``; the study's condition
names are ``mmlang.data.conditions``.
"""
