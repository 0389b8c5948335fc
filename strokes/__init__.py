"""The shipped stroke tables: package data of ``batter.strokes.shipped`` (see pyproject.toml),
found with ``importlib.resources``. ``*.json`` here is the default set; each subfolder is a set
of its own (``hand``: the report's strokes; ``camera``, ``encoders``, ``ground``, ``all``: the
strokes searched under that challenge's noise preset)."""
