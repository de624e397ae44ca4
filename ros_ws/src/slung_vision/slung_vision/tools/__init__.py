"""Offline command-line tools of slung_vision."""
