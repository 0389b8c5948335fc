"""``python -m stroke_search``: the same as ``batter-search``."""

from stroke_search.entry import search

raise SystemExit(search())
