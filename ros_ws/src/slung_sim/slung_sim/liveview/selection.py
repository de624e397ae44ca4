"""Which topics the live view serves: names and shell-style patterns (``/slung/*``).

The default is the graph's topics: every ``/slung/*`` topic (state, wall force,
divergence, tracked angle, drag estimate, camera image, and any a new source adds)
plus ``/diagnostics``. Not ``/clock``: Foxglove places messages by their log time (the
stamps), and the simulator publishes /clock at every step while anyone reads it, so a
viewer of /clock would be a 1 kHz reader of the loop (add it with ``topics`` if wanted).
"""
from __future__ import annotations

import fnmatch
import re
from dataclasses import dataclass

from slung_sim import topics as qos
from slung_sim.errors import SlungSimError

#: The default selection, as the ``topics`` parameter spells it.
DEFAULT_TOPICS: str = f'/slung/*, /tunnel/*, {qos.DIAGNOSTICS_TOPIC}'

_PATTERN_CHARACTERS = re.compile(r'^/[A-Za-z0-9_/*?\[\]~{}-]*$')


@dataclass(frozen=True)
class TopicSelection:
    """A set of absolute topic names and patterns; ``*`` matches across ``/`` too."""

    patterns: tuple[str, ...]

    @classmethod
    def parse(cls, text: str) -> TopicSelection:
        """Patterns separated by commas or white space.

        Raises
        ------
        SlungSimError
            If the text names nothing, or an entry is not an absolute topic name or
            pattern, naming it.
        """
        patterns = tuple(p for p in re.split(r'[,\s]+', text.strip()) if p)
        if not patterns:
            raise SlungSimError(f'topics={text!r}: names no topic (the default is '
                                f'{DEFAULT_TOPICS!r})')
        for pattern in patterns:
            if not _PATTERN_CHARACTERS.match(pattern):
                raise SlungSimError(f'topics: {pattern!r} is not an absolute topic name or '
                                    'pattern (e.g. /slung/load_state or /slung/*)')
        return cls(patterns)

    def matches(self, topic: str) -> bool:
        """Whether ``topic`` is selected."""
        return any(fnmatch.fnmatchcase(topic, pattern) for pattern in self.patterns)
