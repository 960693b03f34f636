"""Experiments: the paper's figures and the studies beyond it, as functions returning results.

Each experiment is a function of a :class:`mfi.model.Model` and options that returns a named
result, plus a ``write_*`` function that puts its CSV/PNG/JSON into a directory.  The CLI only
parses options and calls these.
"""
