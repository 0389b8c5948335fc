"""``python -m batter.play``: the same as ``batter-play``."""

from batter.play.entry import main

raise SystemExit(main())
