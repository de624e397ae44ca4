"""Offline command-line tools; they call the same pure functions as the nodes.

A tool of several modules has a folder (``closed_loop``, ``stability``, ``pitch_survey``,
``speed_sweep``); a tool of one module is a ``*_cli`` module here.
"""
