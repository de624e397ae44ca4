"""Offline command-line tools; they call the same pure functions as the nodes."""
